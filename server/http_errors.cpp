#include "server/http_errors.h"

#include <nlohmann/json.hpp>

namespace pdeface::server {

int http_status(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return 200;
    case StatusCode::kInvalidArgument: return 400;
    case StatusCode::kOutOfRange: return 400;
    case StatusCode::kNotFound: return 404;
    case StatusCode::kDataLoss: return 500;
    case StatusCode::kIoError: return 500;
    case StatusCode::kInternal: return 500;
  }
  return 500;
}

std::string error_body(const std::string& code, const std::string& message, const std::string& field) {
  nlohmann::ordered_json e;
  e["code"] = code;
  e["message"] = message;
  e["field"] = field.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(field);
  // Messages may quote user input; replace invalid UTF-8 rather than throw.
  return nlohmann::ordered_json{{"error", e}}.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string error_body(const Status& status) {
  return error_body(status_code_name(status.code()), status.message(), status.field());
}

std::string default_error_code(int s) {
  switch (s) {
    case 400: return "bad_request";
    case 403: return "forbidden";
    case 404: return "route_not_found";
    case 405: return "method_not_allowed";
    case 408: return "request_timeout";
    case 411: return "length_required";
    case 412: return "precondition_failed";
    case 413: return "payload_too_large";
    case 414: return "uri_too_long";
    case 415: return "unsupported_media_type";
    case 416: return "range_not_satisfiable";
    case 431: return "header_fields_too_large";
    case 503: return "not_ready";
    default: return s >= 500 ? "internal" : "bad_request";
  }
}

std::string default_error_message(int s) {
  switch (s) {
    case 400: return "the request could not be parsed";
    case 403: return "forbidden";
    case 404: return "no such route";
    case 405: return "method not allowed on this route";
    case 413: return "the request body is over the limit";
    case 414: return "the request URI is too long";
    case 416: return "range not satisfiable";
    case 503: return "the service is not ready";
    default: return s >= 500 ? "internal error" : "bad request";
  }
}

}  // namespace pdeface::server
