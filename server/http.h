// Include cpp-httplib through here: httplib.h pulls in <resolv.h>, whose `_res` macro breaks
// Eigen headers included after it, so Eigen comes first.
#pragma once

#include <Eigen/Core>
#include <httplib.h>
