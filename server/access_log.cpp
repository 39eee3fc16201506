#include "server/access_log.h"

#include <ctime>

namespace pdeface::server {

namespace {

// Quotes and control bytes from clients must not forge log fields.
std::string sanitize(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (unsigned char c : s.substr(0, 2048)) {
    if (c == '"' || c == '\\' || c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out.push_back(char(c));
    }
  }
  return out;
}

std::string header_or_dash(const httplib::Request& req, const char* name) {
  const std::string v = req.get_header_value(name);
  return v.empty() ? "-" : sanitize(v);
}

}  // namespace

std::string combined_log_line(const httplib::Request& req, const httplib::Response& res,
                              std::chrono::system_clock::time_point when) {
  const std::time_t t = std::chrono::system_clock::to_time_t(when);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char date[64];
  std::strftime(date, sizeof date, "%d/%b/%Y:%H:%M:%S +0000", &tm);
  std::string target = req.target.empty() ? req.path : req.target;
  const std::string host = req.remote_addr.empty() ? "-" : req.remote_addr;
  const std::string bytes = res.body.empty() ? "-" : std::to_string(res.body.size());
  return host + " - - [" + date + "] \"" + sanitize(req.method) + " " + sanitize(target) + " " +
         sanitize(req.version) + "\" " + std::to_string(res.status) + " " + bytes + " \"" +
         header_or_dash(req, "Referer") + "\" \"" + header_or_dash(req, "User-Agent") + "\"";
}

}  // namespace pdeface::server
