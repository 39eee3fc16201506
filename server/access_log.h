// Access log lines in the Combined Log Format (Apache/nginx "combined"):
//   host - - [13/Dec/2026:05:37:55 +0000] "GET /v1/face?aus=AU12:0.8 HTTP/1.1" 200 5123 "-" "curl/7.88.1"
#pragma once

#include <chrono>
#include <string>

#include "server/http.h"

namespace pdeface::server {

std::string combined_log_line(const httplib::Request& req, const httplib::Response& res,
                              std::chrono::system_clock::time_point when);

}  // namespace pdeface::server
