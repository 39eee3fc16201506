// The check of a request head before httplib parses it: framing, Host, Content-Length vs
// Transfer-Encoding, a body on GET, Content-Encoding, NUL in the path, a Content-Length over
// the body cap, and the limits on the request line, each header line, the header count and
// the head's size. A pure function over the head's bytes, tested alone (tests/hardening).
#pragma once

#include <cstddef>
#include <string>

#include "server/front_limits.h"

namespace pdeface::server {

// What the head check decided. status 0: accepted (possibly with `head` rewritten).
struct HeadVerdict {
  int status = 0;
  std::string code, message, field;
  bool chunked = false;         // body framed by Transfer-Encoding: chunked
  size_t content_length = 0;    // body bytes (when not chunked)
  bool close = false;           // the client asked to close (or HTTP/1.0 without keep-alive)
  std::string path;             // the target's path (for the Allow of a 405)
  std::string allow;            // a 405's Allow header
};

// A refusal: `status` with the JSON error shape's code, message and field.
HeadVerdict head_refusal(int status, std::string code, std::string message, std::string field);

// Checks a complete request head (request line + headers + the empty line, CRLF or LF line
// ends) against `limits`. May rewrite `head`: a POST/PUT/PATCH with neither Content-Length
// nor Transfer-Encoding gets "Content-Length: 0" (RFC 9112 6.3: its body is empty; httplib
// would read until the client closes); a Range of more than one range is dropped (the whole
// representation is sent: one reply, never a multiplied one); an absolute-form target
// ("GET http://host/healthz") becomes its path (RFC 9112 3.2.2); several If-None-Match lines
// become one list (RFC 9110 5.3); Accept-Encoding becomes the codings the server may apply,
// in its order of preference ("br, gzip", "gzip", ...: a coding with q=0 is dropped, so
// httplib's choice by substring is the server's one choice); an HTTP/1.0 keep-alive request
// says "Connection: Keep-Alive" as httplib expects. TRACE and CONNECT get 405 (the caller
// adds Allow), a method the server does not know 501.
HeadVerdict check_request_head(std::string& head, const FrontLimits& limits);

}  // namespace pdeface::server
