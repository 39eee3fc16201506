// Wavefront OBJ text: v (metres), vt, vn and f v/vt/vn lines, 1-based, counter-clockwise.
#pragma once

#include <string>

#include "core/surface/tessellate.h"

namespace pdeface {

// `header` lines are written as # comments first (newlines inside it start new comments).
std::string write_obj(const Mesh& mesh, const std::string& header = {});

}  // namespace pdeface
