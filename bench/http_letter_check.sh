#!/usr/bin/env bash
# Prints how a server binary answers a set of HTTP edge cases (HTTP/1.0 framing, q=0,
# TRACE and an unknown method, If-None-Match on two lines, an absolute-form target), to compare
# two builds side by side. usage: bench/http_letter_check.sh BINARY PORT
set -u
BIN=$1; P=$2
$BIN --port $P --web-root "" > /tmp/hc.log 2>&1 & S=$!
for i in $(seq 60); do curl -s localhost:$P/healthz >/dev/null && break; sleep 0.5; done; sleep 5; curl -s localhost:$P/v1/face -o /dev/null
echo "1.0 gzip rig: $(curl -s --http1.0 -H 'Accept-Encoding: gzip' -D - -o /dev/null localhost:$P/v1/rig | grep -iE 'transfer-encoding|content-length' | tr -d '\r' | tr '\n' ' ')"
echo "q=0 gzip: $(curl -s -H 'Accept-Encoding: gzip;q=0' -D - -o /dev/null localhost:$P/v1/models | grep -i 'content-encoding' | tr -d '\r')"
echo "TRACE: $(curl -s -X TRACE -o /dev/null -w '%{http_code}' localhost:$P/v1/face)"
echo "BREW: $(curl -s -X BREW -o /dev/null -w '%{http_code}' localhost:$P/v1/face)"
E=$(curl -s -D - -o /dev/null localhost:$P/v1/face | grep -i '^etag' | cut -d' ' -f2 | tr -d '\r')
echo "If-None-Match 2 lines: $(curl -s -o /dev/null -w '%{http_code}' -H 'If-None-Match: "x"' -H "If-None-Match: $E" localhost:$P/v1/face)"
echo "absolute-form: $(python3 -c "import socket,sys; s=socket.create_connection((\"127.0.0.1\",$P)); s.sendall(b\"GET http://x/healthz HTTP/1.1\\r\\nHost: x\\r\\nConnection: close\\r\\n\\r\\n\"); print(s.recv(100).split(b\"\\r\\n\")[0].decode())")"
kill $S; wait $S 2>/dev/null
