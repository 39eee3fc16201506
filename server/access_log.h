// Access log lines in the Combined Log Format (Apache/nginx "combined"):
//   host - - [13/Dec/2026:05:37:55 +0000] "GET /v1/face?aus=AU12:0.8 HTTP/1.1" 200 5123 "-" "curl/7.88.1"
// and the sink that writes them: buffered, whole lines only, so a busy server makes one
// write() per buffer instead of one per request.
#pragma once

#include <chrono>
#include <mutex>
#include <string>

#include <spdlog/sinks/base_sink.h>

#include "server/http.h"

namespace pdeface::server {

// `aborted`: the reply was cut short (the reason, logged after the line as "aborted:<reason>")
// and `sent` body bytes reached the client (the bytes field says those, not the full size).
std::string combined_log_line(const httplib::Request& req, const httplib::Response& res,
                              std::chrono::system_clock::time_point when, const char* aborted = nullptr,
                              size_t sent = 0);

// Body bytes of a reply, whether held in `res.body` or sent by a content provider.
size_t reply_body_bytes(const httplib::Response& res);

// A spdlog sink that appends formatted lines to a buffer of `buffer_bytes` and writes the
// buffer to `fd` when the next line would not fit, on flush() and on destruction. Every
// write() holds whole lines (a line longer than the buffer is written alone), so a reader
// of the file never sees half a line. Lines still buffered are lost only if the process
// dies without flushing (SIGKILL, a crash): pair it with spdlog::flush_every and flush on
// exit. Does not own `fd`. Write errors are dropped (a full disk must not stop serving).
class BufferedLineSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  explicit BufferedLineSink(int fd, size_t buffer_bytes = 64u << 10);
  ~BufferedLineSink() override;

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override;
  void flush_() override;

 private:
  void write_all(const char* data, size_t n);

  const int fd_;
  const size_t capacity_;
  std::string buffer_;
};

}  // namespace pdeface::server
