#include "server/access_log.h"

#include <unistd.h>

#include <cerrno>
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
  const size_t body_bytes = reply_body_bytes(res);
  const std::string bytes = body_bytes == 0 ? "-" : std::to_string(body_bytes);
  return host + " - - [" + date + "] \"" + sanitize(req.method) + " " + sanitize(target) + " " +
         sanitize(req.version) + "\" " + std::to_string(res.status) + " " + bytes + " \"" +
         header_or_dash(req, "Referer") + "\" \"" + header_or_dash(req, "User-Agent") + "\"";
}

size_t reply_body_bytes(const httplib::Response& res) {
  return res.body.empty() && res.content_provider_ ? res.content_length_ : res.body.size();
}

BufferedLineSink::BufferedLineSink(int fd, size_t buffer_bytes) : fd_(fd), capacity_(buffer_bytes) {
  buffer_.reserve(capacity_);
}

BufferedLineSink::~BufferedLineSink() {
  std::lock_guard<std::mutex> lock(mutex_);
  flush_();
}

void BufferedLineSink::sink_it_(const spdlog::details::log_msg& msg) {
  spdlog::memory_buf_t line;
  formatter_->format(msg, line);
  if (buffer_.size() + line.size() > capacity_) flush_();
  if (line.size() > capacity_) return write_all(line.data(), line.size());
  buffer_.append(line.data(), line.size());
}

void BufferedLineSink::flush_() {
  write_all(buffer_.data(), buffer_.size());
  buffer_.clear();
}

void BufferedLineSink::write_all(const char* data, size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd_, data, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;
    data += w;
    n -= size_t(w);
  }
}

}  // namespace pdeface::server
