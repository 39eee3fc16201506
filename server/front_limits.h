// The limits of the connection loop in front of httplib (server/http_front.h): what the request
// head check (server/request_head.h) and the connection's stream (server/front_stream.h) enforce.
#pragma once

#include <chrono>
#include <cstddef>

namespace pdeface::server {

struct FrontLimits {
  size_t max_request_line = 8192;      // longer: 414
  size_t max_header_line = 8192;       // one header field line; longer: 431
  size_t max_header_count = 100;       // more: 431
  size_t max_head_bytes = 32u << 10;   // request line + headers; more: 431
  size_t max_body_bytes = 64u << 10;   // Content-Length over it: 413 at once; chunked: 413 when passed
  std::chrono::milliseconds request_timeout{10000};  // whole head + body
  std::chrono::milliseconds keep_alive_timeout{5000};
  std::chrono::milliseconds write_timeout{10000};
  // A reply being written must reach its client at min_send_rate bytes a second or more,
  // measured over each min_rate_window: a slower reader is dropped (its reply cut, logged as
  // aborted "slow_reader"), so slow readers cannot hold replies' bytes indefinitely. 0: off.
  size_t min_send_rate = 16u << 10;
  std::chrono::milliseconds min_rate_window{10000};
  size_t keep_alive_max_requests = 1000;
  // Bytes every connection may buffer without asking the budget (a request of a few KiB).
  size_t connection_allowance = 2u << 10;
  // Bytes beyond the allowances, all connections together: heads, bodies and httplib's copy
  // of them (reserved as twice the head and twice the body: its strings grow by doubling).
  size_t buffer_budget_bytes = 2u << 20;
};

}  // namespace pdeface::server
