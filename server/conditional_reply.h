// The step the mesh and rig routes share between preparing a request and building its reply:
// the validators, If-None-Match (304 for GET and HEAD, 412 otherwise, RFC 9110 13.1.2) and
// the reply's reservation in the work budget (503 busy with Retry-After when it cannot be
// had in time). Declared apart from routes.h so that only the two route files include it.
#pragma once

#include <cstddef>
#include <string>

#include "server/routes.h"

namespace pdeface::server {

// Sets ETag (`weak`: W/ in front, for a content-coded reply), Cache-Control and Vary:
// Accept-Encoding, then answers a matching If-None-Match or takes `work` bytes of ctx.replies.
// True when `res` is finished (304, 412 or 503); false when the caller builds the reply (and
// releases the bytes with release_reply_bytes, connection_pool.h).
bool answer_conditional_or_hold(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
                                const std::string& etag, bool weak, const char* cache_control, size_t work);

}  // namespace pdeface::server
