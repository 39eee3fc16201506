// The task queue the HTTP server runs connections on. httplib ties a connection to one thread
// for its whole life, keep-alive idling included, so a fixed pool of N threads is starved by
// N idle keep-alive clients (new clients then wait out the keep-alive timeout). This pool
// gives every connection a thread of its own, made on demand up to `max_threads` and reused
// afterwards; threads idle longer than `idle_exit` above `min_threads` exit. Beyond
// `max_threads` connections wait in arrival order, and the overload handler is told how many
// threads are missing (the server then closes connections that are only waiting on their
// clients: server/http_front.h shed_waiting). CPU-heavy work is bounded separately
// (ComputeGate), so thousands of connections never mean thousands of concurrent solves.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <list>
#include <map>
#include <mutex>
#include <semaphore>
#include <thread>
#include <vector>

#include "server/http.h"

namespace pdeface::server {

class ConnectionPool : public httplib::TaskQueue {
 public:
  ConnectionPool(size_t min_threads, size_t max_threads,
                 std::chrono::milliseconds idle_exit = std::chrono::seconds(30));
  ~ConnectionPool() override;
  ConnectionPool(const ConnectionPool&) = delete;
  ConnectionPool& operator=(const ConnectionPool&) = delete;

  void enqueue(std::function<void()> fn) override;
  // Runs the queued connections to completion, then joins every thread.
  void shutdown() override;

  size_t threads() const;  // live threads
  size_t busy() const;     // threads serving a connection now
  // Connections queued that no thread, idle, starting or still to be made, will take now.
  size_t backlog() const;
  // Called (outside the pool's lock, on the accepting thread) with backlog() when a new
  // connection finds every thread taken. Set before the pool runs.
  void set_overload_handler(std::function<void(size_t)> handler) { overload_ = std::move(handler); }

 private:
  void spawn_locked();
  void worker(std::list<std::thread>::iterator self);
  void reap_locked();
  size_t backlog_locked() const;

  const size_t min_threads_, max_threads_;
  const std::chrono::milliseconds idle_exit_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable exited_;
  std::deque<std::function<void()>> jobs_;
  std::list<std::thread> threads_;
  std::vector<std::thread> finished_;  // exited workers, joined on the next enqueue / shutdown
  size_t idle_ = 0;
  size_t starting_ = 0;  // made, not yet looking for a job
  bool shutdown_ = false;
  std::function<void(size_t)> overload_;
};

// At most `slots` holders at once (the solve + encode of a mesh reply holds one): bounds CPU
// oversubscription and the peak memory of replies in flight to slots x the largest reply.
class ComputeGate {
 public:
  explicit ComputeGate(int slots) : slots_(slots < 1 ? 1 : slots) {}
  // Waits up to `timeout` for a slot; false when none freed up (the caller answers 503).
  bool acquire(std::chrono::milliseconds timeout) { return slots_.try_acquire_for(timeout); }
  void release() { slots_.release(); }

 private:
  std::counting_semaphore<4096> slots_;
};

// Bytes of mesh replies being sent at once (ServerOptions::reply_budget_bytes): a reply
// waits until its size fits (one larger than the budget is sent alone), and holds it until
// httplib has written it (the logger runs after the write, on the same thread). Bounds the
// replies' part of the peak memory however many clients fetch large meshes at once.
class ByteBudget {
 public:
  explicit ByteBudget(size_t bytes) : budget_(bytes < 1 ? 1 : bytes) {}
  // Waits up to `timeout`; false when the bytes did not fit by then (the caller answers 503).
  // More than the whole budget is clamped to it (callers refuse such requests beforehand).
  bool acquire(size_t bytes, std::chrono::milliseconds timeout);
  size_t capacity() const { return budget_; }
  void release(size_t bytes);
  size_t in_use() const;

 private:
  const size_t budget_;
  mutable std::mutex mutex_;
  std::condition_variable freed_;
  size_t in_use_ = 0;
};

// The part of the work budget that encoded replies being written to their clients may hold
// (ServerOptions::send_budget_bytes). A reply's bytes stay in the work budget (the one
// memory ledger) from its build until its last byte is written, but once encoded they count
// here instead of against builds: however many slow clients read, builds keep the rest of
// the work budget. Replies sent from one shared body (the cached bytes) count that body once
// however many connections send it; each connection's own bytes (a copy, a compressed body,
// zlib's state) count for it. One connection's reply may hold at most `per_connection`
// bytes, all together at most `total`; a reply waits for room (the caller answers 503 when it
// did not come in time, or never can).
class SendBudget {
 public:
  SendBudget(ByteBudget& work, size_t total, size_t per_connection)
      : work_(work), total_(total < 1 ? 1 : total),
        per_connection_(std::min(per_connection < 1 ? 1 : per_connection, total_)) {}
  // `shared`: bytes of the body at `key` (nullptr: none); `own`: this reply's alone;
  // `held_work`: the caller's reservation in the work budget, handed over (given back on
  // failure too). False when the bytes did not fit in `timeout`, or never can.
  bool acquire(const void* key, size_t shared, size_t own, size_t held_work, std::chrono::milliseconds timeout);
  void release(const void* key, size_t own);
  size_t capacity() const { return total_; }
  size_t per_connection() const { return per_connection_; }
  size_t in_use() const;

 private:
  ByteBudget& work_;
  const size_t total_, per_connection_;
  mutable std::mutex mutex_;
  std::condition_variable freed_;
  size_t in_use_ = 0;
  struct Shared {
    size_t refs = 0, bytes = 0;
  };
  std::map<const void*, Shared> shared_;
};

// This thread's send reservation (the reply being written): the server's post-routing
// handler takes it, the logger (after the write) gives it back. The body a route sends from
// shared bytes names them with set_send_body() first.
void set_send_body(const void* key, size_t bytes, size_t own_extra);
// Takes this thread's work reservation over (hold_reply_bytes) with the reply's bytes.
bool hold_send_bytes(SendBudget* budget, size_t own, std::chrono::milliseconds timeout);
size_t held_send_bytes();
void release_send_bytes();
void clear_send_body();
size_t pending_send_bytes();  // the bytes set_send_body() named, not yet held

// This thread's reply reservation: hold_reply_bytes() takes it (one per request), and
// release_reply_bytes() (the logger, after the write) gives it back.
// Hands back to the system the pages of this thread's stack below the caller's frame (less
// a margin): a connection thread's deepest request (regex matching of a long path, httplib's
// buffers) would otherwise keep its pages resident for the thread's whole life, about
// 30 KiB a thread, which --max-connections threads multiply. A no-op on the main thread.
void release_unused_stack();

bool hold_reply_bytes(ByteBudget* budget, size_t bytes, std::chrono::milliseconds timeout);
// Changes this thread's reservation to `bytes` (less: at once; more: waits up to `timeout`,
// false when they did not fit, the reservation then unchanged).
bool resize_reply_bytes(size_t bytes, std::chrono::milliseconds timeout);
size_t held_reply_bytes();  // this thread's reservation, 0 without one
void release_reply_bytes();
void forget_reply_bytes();  // the reservation now belongs to someone else (SendBudget)

}  // namespace pdeface::server
