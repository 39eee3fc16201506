// Milliseconds elapsed on the steady clock: the Server-Timing durations of mesh and rig replies.
#pragma once

#include <chrono>

namespace pdeface::server {

using SteadyClock = std::chrono::steady_clock;

inline double ms_since(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

}  // namespace pdeface::server
