// The one place that maps core StatusCode to an HTTP status, and the one JSON error shape
// every failure is sent in: {"error": {"code": "...", "message": "...", "field": "..."}}.
#pragma once

#include <string>

#include "core/base/status.h"

namespace pdeface::server {

// kInvalidArgument, kOutOfRange -> 400; kNotFound -> 404; kDataLoss, kIoError, kInternal -> 500.
int http_status(StatusCode code);

// The error body. `code` is a snake_case key ("invalid_argument", "route_not_found", ...);
// `field` names the request field ("aus.AU12", "body", "resolution.v_samples"), may be empty
// (then it is sent as null).
std::string error_body(const std::string& code, const std::string& message, const std::string& field);
std::string error_body(const Status& status);

// The error code and message httplib-level failures get when no handler wrote a body
// (unknown route 404, body over the limit 413, malformed request 400, ...).
std::string default_error_code(int http_status);
std::string default_error_message(int http_status);

}  // namespace pdeface::server
