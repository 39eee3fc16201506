#include "server/memory_trimmer.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>

#include <fcntl.h>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace pdeface::server {

namespace {

// Returns the allocator's free pages to the system (glibc: every arena, pages in the middle
// of the heap included); a no-op elsewhere.
void release_free_memory() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

}  // namespace

size_t resident_bytes() {
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char buf[128];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return 0;
  buf[n] = '\0';
  unsigned long size = 0, resident = 0;
  if (std::sscanf(buf, "%lu %lu", &size, &resident) != 2) return 0;
  return size_t(resident) * size_t(::sysconf(_SC_PAGESIZE));
}

AllocatorFigures allocator_figures() {
  AllocatorFigures f;
#if defined(__GLIBC__) && (__GLIBC__ > 2 || __GLIBC_MINOR__ >= 33)
  const struct mallinfo2 mi = mallinfo2();
  f.in_use = mi.uordblks + mi.hblkhd;
  f.free = mi.fordblks;
#endif
  return f;
}

MemoryTrimmer::MemoryTrimmer() : thread_([this] { run(); }) {}

MemoryTrimmer::~MemoryTrimmer() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void MemoryTrimmer::note_released() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    due_ = true;
  }
  wake_.notify_one();
}

void MemoryTrimmer::run() {
  // Without trimming, 90 sequential uncached faces left ~35 MB of free but resident memory.
  // Trimming after every few builds kept that down but made the next build fault its working
  // set back in (0.6 ms of a 9 ms uncached request, measured with pdeface_server_bench). So
  // the free pages go back only when the resident set has grown kTrimSlack past the lowest it
  // has been since the last trim: the working set stays warm and the free-but-resident part
  // stays under the slack.
  // And at most kIdle after the first note since the last trim, the free pages go back
  // whatever the slack: a server that goes idle, or goes on serving only light requests
  // (health checks, metrics scrapes: each notes, so waiting for the notes to stop would wait
  // for ever), returns near its start-up figure within kIdle. Under load that is one trim
  // every kIdle, not one per build.
  constexpr size_t kTrimSlack = size_t(4) << 20;
  constexpr auto kIdle = std::chrono::seconds(2);
  size_t floor = resident_bytes();
  std::optional<std::chrono::steady_clock::time_point> deadline;  // of the next trim
  auto trim = [&] {
    release_free_memory();
    floor = resident_bytes();
    trims_.fetch_add(1, std::memory_order_relaxed);
  };
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    const auto pending = [&] { return due_ || stop_; };
    if (deadline) {
      if (!wake_.wait_until(lock, *deadline, pending)) {
        deadline.reset();
        lock.unlock();
        trim();
        lock.lock();
        continue;
      }
    } else {
      wake_.wait(lock, pending);
    }
    if (stop_) return;
    due_ = false;
    if (!deadline) deadline = std::chrono::steady_clock::now() + kIdle;
    lock.unlock();
    const size_t now = resident_bytes();
    if (now == 0 || now > floor + kTrimSlack) {  // 0: no /proc, trim every time
      trim();
    } else {
      floor = std::min(floor, now);  // memory given back meanwhile (evictions, a reload) lowers it
    }
    lock.lock();
  }
}

}  // namespace pdeface::server
