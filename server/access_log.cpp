#include "server/access_log.h"

#include <unistd.h>

#include <cerrno>
#include <ctime>
#include <string_view>

namespace pdeface::server {

namespace {

// Quotes and control bytes from clients must not forge log fields.
std::string sanitize(std::string_view s) {
  s = s.substr(0, 2048);
  std::string out;
  out.reserve(s.size());
  for (unsigned char c : s) {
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
                              std::chrono::system_clock::time_point when, const char* aborted, size_t sent) {
  // The date is formatted once per second and thread (gmtime_r + strftime per line showed
  // in profiles of the cached path).
  thread_local std::time_t last = -1;
  thread_local char date[64];
  const std::time_t t = std::chrono::system_clock::to_time_t(when);
  if (t != last) {
    std::tm tm{};
    gmtime_r(&t, &tm);
    std::strftime(date, sizeof date, "%d/%b/%Y:%H:%M:%S +0000", &tm);
    last = t;
  }
  const std::string& target = req.target.empty() ? req.path : req.target;
  const size_t body_bytes = aborted ? sent : reply_body_bytes(res);
  std::string line;
  line.reserve(128 + target.size());
  line += req.remote_addr.empty() ? std::string_view("-") : std::string_view(req.remote_addr);
  line += " - - [";
  line += date;
  line += "] \"";
  line += sanitize(req.method);
  line += ' ';
  line += sanitize(target);
  line += ' ';
  line += sanitize(req.version);
  line += "\" ";
  line += std::to_string(res.status);
  line += ' ';
  line += body_bytes == 0 ? "-" : std::to_string(body_bytes);
  line += " \"";
  line += header_or_dash(req, "Referer");
  line += "\" \"";
  line += header_or_dash(req, "User-Agent");
  line += '"';
  if (aborted) {
    line += " \"aborted:";
    line += aborted;
    line += '"';
  }
  return line;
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
