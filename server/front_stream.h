// The connection's Stream, which httplib's process_request reads the request from and writes
// the reply to:
//   - the whole request head is read first, under one deadline (read_timeout for head and
//     body together, so a trickled request is dropped, not served after 25 s) and within
//     limits on the request line and the head's size;
//   - a request body is capped at its cap however it is framed (chunked included);
//   - one read buffer for the connection's life, so pipelined requests are all answered in order;
//   - poll() instead of select() (no FD_SETSIZE limit); idle keep-alive connections sleep in
//     poll() (no CPU) and wake on a pipe;
//   - the bytes its buffer and httplib's copy of the request hold beyond a small allowance
//     come from a BufferBudget shared by all connections;
//   - a reply is written without blocking in send(), within write_timeout and the minimum rate.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/front_limits.h"
#include "server/http.h"

namespace pdeface::server {

// The bytes every connection's buffers hold beyond their allowances, all connections
// together (FrontLimits::buffer_budget_bytes).
class BufferBudget {
 public:
  virtual ~BufferBudget() = default;
  virtual bool take(size_t bytes) = 0;  // false (nothing taken) when the budget cannot
  virtual void give(size_t bytes) = 0;
};

// One connection as its owner thread and a shedding thread see it. `state` is the handshake
// between them: only a connection the owner marked waiting (1) can be taken (2).
struct FrontConnection {
  int sock = -1;
  std::atomic<int> state{0};        // 0: busy, 1: waiting on the client, 2: shed
  std::atomic<bool> idle{false};    // waiting between requests (keep-alive)
  std::atomic<int64_t> since{0};    // when the idle wait, or the request's head, began
};

// What this thread's stream saw of the request and the reply it serves (httplib calls the
// error handler and the logger on the connection's thread, inside process_request).
struct StreamEvents {
  bool body_over = false;        // a body read hit the cap
  bool timed_out = false;        // a read passed the request's deadline
  bool buffers_full = false;     // a read stopped: the buffer budget was spent
  size_t body_sent = 0;          // the reply's body bytes that reached the socket
  const char* abort = nullptr;   // why the reply was cut short, nullptr when it was not
};
StreamEvents& stream_events();

// Nanoseconds of the steady clock (FrontConnection::since).
int64_t steady_now_ns();

// Reads and drops what the client still sends (up to a bound) before closing, so the kernel
// does not answer unread bytes with a reset that can destroy the reply in flight.
void linger_close(int sock);

class FrontStream final : public httplib::Stream {
 public:
  FrontStream(int sock, const FrontLimits& limits, BufferBudget& budget, FrontConnection& conn)
      : sock_(sock), limits_(limits), budget_(budget), conn_(conn) {}
  ~FrontStream() override;

  enum class Head { kOk, kClosed, kTimeout, kLineTooLong, kTooLarge, kBusy, kError };

  // Waits up to `wait` for the next request's first byte (or until `wake` is readable).
  // `idle`: between requests (shed first). False also when the connection was shed.
  // `release_stack`: an idle wait hands the thread's unused stack pages back first.
  bool wait_for_request(std::chrono::milliseconds wait, int wake, bool idle, bool release_stack);
  // Reads the next request head into `head` (the buffer keeps it, and what follows) before
  // the deadline.
  Head read_head(std::string& head);
  // Replaces the head just read (maybe rewritten) and starts the request: httplib reads the
  // head again from the buffer, then at most `body_cap` bytes of body. False (nothing
  // changed) when the buffer budget cannot take httplib's copy of the head and body.
  bool begin_request(const std::string& original, const std::string& head, size_t body_cap);
  // After process_request: httplib's copies are gone.
  void end_request();
  size_t consumed() const { return base_ + pos_; }
  size_t head_len() const { return head_len_; }
  // Starts the reply of the next request: the head's end is looked for again and the rate
  // is measured from its first write.
  void begin_reply();

  bool is_readable() const override;
  bool is_writable() const override;
  ssize_t read(char* ptr, size_t size) override;
  ssize_t write(const char* ptr, size_t size) override;
  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(false, ip, port); }
  // httplib's process_request answers 500 for a socket >= FD_SETSIZE, because its own
  // SocketStream uses select(); this Stream uses poll() only, and httplib uses socket() for
  // nothing else on the server side, so it gets a number below FD_SETSIZE.
  socket_t socket() const override;

 private:
  using Clock = std::chrono::steady_clock;

  // Appends up to `want` bytes from the socket, waiting until the deadline. 0: closed (or
  // shed); -1: the deadline passed, or the buffer budget is spent (buffers_full).
  int fill(size_t want);
  // Waits until the socket takes more bytes: false (abort says why) after write_timeout
  // without room, or when the reply has fallen under the minimum rate.
  bool wait_writable();
  // At the end of each window, the bytes sent in it must be the minimum rate's.
  bool rate_ok(Clock::time_point now);
  // Counts the body bytes written (those after the reply head's empty line).
  void count_sent(const char* p, size_t n);
  // The owner marks the connection waiting on its client around each poll for input; a
  // shedding thread can take it only then. False: it was shed.
  bool begin_wait();
  bool end_wait();
  // Makes the reservation cover a buffer of `size` bytes (libstdc++ at least doubles a
  // string's capacity when it grows it). False when the budget cannot.
  bool grow_for(size_t size);
  bool cover(size_t capacity);
  // Gives back what the buffer no longer needs (a large capacity left over is shrunk first).
  void settle();
  bool poll_one(short events, int timeout_ms) const;
  void address(bool peer, std::string& ip, int& port) const;

  const int sock_;
  const FrontLimits& limits_;
  BufferBudget& budget_;
  FrontConnection& conn_;
  std::string buf_;
  size_t reserved_ = 0;          // of the buffer budget, for buf_ beyond the allowance
  size_t request_reserved_ = 0;  // of the buffer budget, for httplib's copy of this request
  size_t base_ = 0;      // bytes of this request dropped from the buffer's front (body reads)
  size_t pos_ = 0;       // next byte httplib reads
  size_t head_len_ = 0;  // the current request's head, at the buffer's start
  size_t body_cap_ = 0;
  Clock::time_point deadline_ = Clock::now();
  bool writing_ = false;             // the current reply's first byte was written
  size_t head_match_ = 0;            // bytes of the reply head's final CRLF CRLF seen
  Clock::time_point window_start_;   // the rate's current window
  size_t window_bytes_ = 0;          // bytes sent in it
};

}  // namespace pdeface::server
