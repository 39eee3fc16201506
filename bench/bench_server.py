"""Shared by the Python bench programs (connection_memory.py, request_peaks.py, hostile_mix.py):
a pdeface-server child process started on a free port and waited for, its memory read from
/proc, and a reply read off a socket."""
import re
import subprocess


def start_server(binary, extra_args=(), on_line=None):
    """Starts `binary` --port 0 --web-root '' (its defaults otherwise, plus `extra_args`) and
    reads its stderr until it logs that it is ready. Returns (process, port); the process's
    stderr is a text pipe the caller keeps draining when the server logs on. `on_line`, when
    given, sees every line logged before ready."""
    p = subprocess.Popen([binary, "--port", "0", "--web-root", "", *extra_args], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    port = None
    for line in p.stderr:
        m = re.search(r"listening on http://127\.0\.0\.1:(\d+)", line)
        if m:
            port = int(m.group(1))
        if on_line:
            on_line(line)
        if "ready:" in line:
            break
    if port is None:
        p.kill()
        raise RuntimeError("%s did not become ready" % binary)
    return p, port


def mem(pid, threads=False):
    """VmRSS and VmHWM of process `pid` in MiB (and its thread count as Threads when asked)."""
    keys = ("VmRSS", "VmHWM", "Threads") if threads else ("VmRSS", "VmHWM")
    out = {}
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith(keys):
                k, v = line.split(":")
                out[k] = int(v.split()[0]) / (1 if k == "Threads" else 1024.0)
    return out


def read_reply(s, limit=None, chunk=1 << 16):
    """What the server sends on socket `s` until it closes the connection (or, with `limit`,
    once at least `limit` bytes have come)."""
    got = b""
    while limit is None or len(got) < limit:
        d = s.recv(chunk)
        if not d:
            break
        got += d
    return got
