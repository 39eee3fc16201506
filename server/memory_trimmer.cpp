#include "server/memory_trimmer.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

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
  // Once the notes stop (the load ended) for kIdle, the free pages go back whatever the
  // slack: an idle server's resident set returns near its start-up figure (after reloads and
  // storms the heap keeps tens of MB of free pages otherwise).
  constexpr size_t kTrimSlack = size_t(4) << 20;
  constexpr auto kIdle = std::chrono::seconds(2);
  size_t floor = resident_bytes();
  bool active = false;  // notes came since the last idle trim
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    if (active) {
      if (!wake_.wait_for(lock, kIdle, [&] { return due_ || stop_; })) {
        lock.unlock();
        release_free_memory();
        floor = resident_bytes();
        trims_.fetch_add(1, std::memory_order_relaxed);
        lock.lock();
        active = false;
        continue;
      }
    } else {
      wake_.wait(lock, [&] { return due_ || stop_; });
    }
    if (stop_) return;
    due_ = false;
    active = true;
    lock.unlock();
    const size_t now = resident_bytes();
    if (now == 0 || now > floor + kTrimSlack) {  // 0: no /proc, trim every time
      release_free_memory();
      floor = resident_bytes();
      trims_.fetch_add(1, std::memory_order_relaxed);
    } else {
      floor = std::min(floor, now);  // memory given back meanwhile (evictions, a reload) lowers it
    }
    lock.lock();
  }
}

}  // namespace pdeface::server
