// Gives the allocator's free pages back to the system after builds, on a thread of its own
// so that no request waits for it: a build's temporaries (samples, mesh, Draco's buffers: a
// few MB) are freed around the replies the cache keeps, so the heap cannot shrink from its
// top and fragments. Reads the resident set from /proc/self/statm; glibc's malloc_trim does
// the work (a no-op elsewhere).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>

namespace pdeface::server {

// This process's resident set in bytes (/proc/self/statm), 0 where that cannot be read.
size_t resident_bytes();

// The allocator's own figures (glibc mallinfo2; zeros elsewhere): bytes handed out to the
// program (heap and mmapped chunks) and free bytes it keeps in its heaps.
struct AllocatorFigures {
  size_t in_use = 0, free = 0;
};
AllocatorFigures allocator_figures();

class MemoryTrimmer {
 public:
  MemoryTrimmer();   // starts the thread
  ~MemoryTrimmer();  // stops and joins it
  MemoryTrimmer(const MemoryTrimmer&) = delete;
  MemoryTrimmer& operator=(const MemoryTrimmer&) = delete;

  // Memory was released (a build ended, a large reply was written): look at the resident set.
  void note_released();
  // Times free pages went back to the system.
  uint64_t trims() const { return trims_.load(std::memory_order_relaxed); }

 private:
  void run();

  std::atomic<uint64_t> trims_{0};
  std::mutex mutex_;
  std::condition_variable wake_;
  bool due_ = false, stop_ = false;
  std::thread thread_;  // last: started once the rest is built
};

}  // namespace pdeface::server
