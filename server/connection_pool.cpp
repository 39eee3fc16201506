#include "server/connection_pool.h"

#include <pthread.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>

namespace pdeface::server {

ConnectionPool::ConnectionPool(size_t min_threads, size_t max_threads, std::chrono::milliseconds idle_exit)
    : min_threads_(std::max<size_t>(1, min_threads)),
      max_threads_(std::max(max_threads, std::max<size_t>(1, min_threads))),
      idle_exit_(idle_exit) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (size_t i = 0; i < min_threads_; ++i) spawn_locked();
}

ConnectionPool::~ConnectionPool() { shutdown(); }

void ConnectionPool::spawn_locked() {
  ++starting_;
  threads_.emplace_front();
  auto self = threads_.begin();
  *self = std::thread([this, self] { worker(self); });
}

void ConnectionPool::reap_locked() {
  for (std::thread& t : finished_) {
    if (t.joinable()) t.join();  // already exited: returns at once
  }
  finished_.clear();
}

void ConnectionPool::enqueue(std::function<void()> fn) {
  size_t missing = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    reap_locked();
    jobs_.push_back(std::move(fn));
    // Every queued connection needs a thread of its own now: idle ones first, then new ones.
    if (jobs_.size() > idle_ + starting_ && threads_.size() < max_threads_) spawn_locked();
    wake_.notify_one();
    missing = backlog_locked();
  }
  if (missing && overload_) overload_(missing);
}

size_t ConnectionPool::backlog_locked() const {
  const size_t free = idle_ + starting_ + (max_threads_ - std::min(max_threads_, threads_.size()));
  return jobs_.size() > free ? jobs_.size() - free : 0;
}

size_t ConnectionPool::backlog() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return backlog_locked();
}

void ConnectionPool::worker(std::list<std::thread>::iterator self) {
  std::unique_lock<std::mutex> lock(mutex_);
  --starting_;
  for (;;) {
    ++idle_;
    const bool woke = wake_.wait_for(lock, idle_exit_, [&] { return shutdown_ || !jobs_.empty(); });
    --idle_;
    if (jobs_.empty()) {
      if (shutdown_) break;
      if (!woke && threads_.size() > min_threads_) break;  // idle too long: shrink
      continue;
    }
    std::function<void()> job = std::move(jobs_.front());
    jobs_.pop_front();
    lock.unlock();
    job();
    job = nullptr;  // release what the connection held before going idle
    release_unused_stack();
    lock.lock();
  }
  // Hand our own handle to whoever reaps next (a thread cannot join itself).
  finished_.push_back(std::move(*self));
  threads_.erase(self);
  exited_.notify_all();
}

void ConnectionPool::shutdown() {
  std::unique_lock<std::mutex> lock(mutex_);
  shutdown_ = true;
  wake_.notify_all();
  // Workers finish the queued connections, then exit; wait until all have.
  exited_.wait(lock, [&] { return threads_.empty(); });
  reap_locked();
}

size_t ConnectionPool::threads() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return threads_.size();
}

size_t ConnectionPool::busy() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return threads_.size() - idle_;
}

bool ByteBudget::acquire(size_t bytes, std::chrono::milliseconds timeout) {
  bytes = std::min(std::max<size_t>(bytes, 1), budget_);
  std::unique_lock<std::mutex> lock(mutex_);
  if (!freed_.wait_for(lock, timeout, [&] { return in_use_ + bytes <= budget_; })) return false;
  in_use_ += bytes;
  return true;
}

void ByteBudget::release(size_t bytes) {
  bytes = std::min(std::max<size_t>(bytes, 1), budget_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    in_use_ -= std::min(bytes, in_use_);
  }
  freed_.notify_all();
}

size_t ByteBudget::in_use() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return in_use_;
}

void release_unused_stack() {
  thread_local uintptr_t low = 0, high = 0;  // the stack's extent (it grows down from high)
  thread_local bool known = false;
  if (!known) {
    known = true;
    pthread_attr_t attr;
    if (pthread_getattr_np(pthread_self(), &attr) == 0) {
      void* addr = nullptr;
      size_t size = 0;
      if (pthread_attr_getstack(&attr, &addr, &size) == 0) {
        low = reinterpret_cast<uintptr_t>(addr);
        high = low + size;
      }
      pthread_attr_destroy(&attr);
    }
    if (::getpid() == ::gettid()) low = 0;  // the main thread's stack is not ours to trim
  }
  if (!low) return;
  static const uintptr_t page = uintptr_t(::sysconf(_SC_PAGESIZE));
  // The real frame, not a local's address: under ASan's detect_stack_use_after_return locals
  // live on a heap "fake stack", and trimming below one of those would free live frames.
  const uintptr_t frame = reinterpret_cast<uintptr_t>(__builtin_frame_address(0));
  if (frame <= low || frame > high) return;  // not on this thread's stack: leave it alone
  const uintptr_t end = (frame - 4096) & ~(page - 1);  // well below this frame and the red zone
  if (end > low + page) ::madvise(reinterpret_cast<void*>(low), end - low, MADV_DONTNEED);
}

namespace {
thread_local ByteBudget* t_reply_budget = nullptr;
thread_local size_t t_reply_bytes = 0;
}  // namespace

bool hold_reply_bytes(ByteBudget* budget, size_t bytes, std::chrono::milliseconds timeout) {
  release_reply_bytes();
  if (!budget) return true;
  if (!budget->acquire(bytes, timeout)) return false;
  t_reply_budget = budget;
  t_reply_bytes = bytes;
  return true;
}

bool resize_reply_bytes(size_t bytes, std::chrono::milliseconds timeout) {
  ByteBudget* budget = t_reply_budget;
  if (!budget) return true;
  const size_t held = std::min(std::max<size_t>(t_reply_bytes, 1), budget->capacity());
  const size_t want = std::min(std::max<size_t>(bytes, 1), budget->capacity());
  if (want < held) {
    budget->release(held - want);
  } else if (want > held && !budget->acquire(want - held, timeout)) {
    return false;
  }
  t_reply_bytes = want;
  return true;
}

size_t held_reply_bytes() { return t_reply_budget ? t_reply_bytes : 0; }

void forget_reply_bytes() {
  t_reply_budget = nullptr;
  t_reply_bytes = 0;
}

void release_reply_bytes() {
  if (t_reply_budget) t_reply_budget->release(t_reply_bytes);
  t_reply_budget = nullptr;
  t_reply_bytes = 0;
}

bool SendBudget::acquire(const void* key, size_t shared, size_t own, size_t held_work, std::chrono::milliseconds timeout) {
  if (shared + own > per_connection_) {
    if (held_work) work_.release(held_work);
    return false;
  }
  size_t need = 0;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    auto needed = [&] {
      if (!key) return own;
      auto it = shared_.find(key);
      return own + (it == shared_.end() ? shared : 0);
    };
    if (!freed_.wait_for(lock, timeout, [&] { return in_use_ + needed() <= total_; })) {
      lock.unlock();
      if (held_work) work_.release(held_work);
      return false;
    }
    need = needed();
    in_use_ += need;
    if (key) {
      Shared& s = shared_[key];
      if (s.refs++ == 0) s.bytes = shared;
    }
  }
  // The work budget holds exactly what is counted here: the caller's reservation is cut or
  // topped up to it.
  if (held_work > need) {
    work_.release(held_work - need);
  } else if (need > held_work && !work_.acquire(need - held_work, timeout)) {
    if (held_work) work_.release(held_work);
    std::lock_guard<std::mutex> lock(mutex_);
    in_use_ -= need;
    if (key && --shared_[key].refs == 0) shared_.erase(key);
    freed_.notify_all();
    return false;
  }
  return true;
}

void SendBudget::release(const void* key, size_t own) {
  size_t back = own;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (key) {
      auto it = shared_.find(key);
      if (it != shared_.end() && --it->second.refs == 0) {
        back += it->second.bytes;
        shared_.erase(it);
      }
    }
    back = std::min(back, in_use_);
    in_use_ -= back;
  }
  if (back) work_.release(back);
  freed_.notify_all();
}

size_t SendBudget::in_use() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return in_use_;
}

namespace {
thread_local const void* t_send_key = nullptr;  // the shared body of the next reply
thread_local size_t t_send_shared = 0, t_send_extra = 0;
thread_local SendBudget* t_send_budget = nullptr;
thread_local const void* t_send_held_key = nullptr;
thread_local size_t t_send_own = 0;
}  // namespace

void set_send_body(const void* key, size_t bytes, size_t own_extra) {
  t_send_key = key;
  t_send_shared = bytes;
  t_send_extra = own_extra;
}

void clear_send_body() { set_send_body(nullptr, 0, 0); }

size_t pending_send_bytes() { return t_send_shared + t_send_extra; }

bool hold_send_bytes(SendBudget* budget, size_t own, std::chrono::milliseconds timeout) {
  release_send_bytes();
  const void* key = t_send_key;
  const size_t shared = t_send_shared;
  own += t_send_extra;
  clear_send_body();
  if (!budget || (!key && own == 0)) {
    release_reply_bytes();
    return true;
  }
  // The work reservation is handed over whole (hold_reply_bytes' budget must be this one's).
  // What the work budget really holds for this thread (ByteBudget counts at least 1 byte and
  // at most its capacity).
  const size_t held = t_reply_budget ? std::min(std::max<size_t>(t_reply_bytes, 1), t_reply_budget->capacity()) : 0;
  forget_reply_bytes();
  if (!budget->acquire(key, shared, own, held, timeout)) return false;
  t_send_budget = budget;
  t_send_held_key = key;
  t_send_own = own;
  return true;
}

size_t held_send_bytes() { return t_send_budget ? t_send_own + (t_send_held_key ? 1 : 0) : 0; }

void release_send_bytes() {
  if (t_send_budget) t_send_budget->release(t_send_held_key, t_send_own);
  t_send_budget = nullptr;
  t_send_held_key = nullptr;
  t_send_own = 0;
}

}  // namespace pdeface::server
