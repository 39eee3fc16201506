// A face request in model-independent terms (AU names, an expression, weights) and its
// resolution against one model into descriptor weights. Shared by the CLI and the server.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/face_model.h"
#include "core/status.h"

namespace pdeface {

struct FaceRequest {
  // Raw AU names as the user wrote them ("AU12", "12", "L12", or ARKit / ICT shape names
  // such as "mouthSmileLeft", "mouthSmile_L", see core/arkit.h) with weights; order kept for
  // error messages. Each weight must be finite and in [kMinWeight, kMaxWeight].
  std::vector<std::pair<std::string, double>> aus;
  std::string expression;          // empty, "neutral", or a name from expressions()
  double expression_weight = 1.0;  // in [kMinWeight, kMaxWeight]
};

struct ResolvedRequest {
  DescriptorWeights weights;                 // ascending descriptor index, no zero weights
  std::map<std::string, double> named;       // canonical descriptor name -> total weight
  // Expression AUs this model has no descriptor for, and ARKit shapes (ARKit spelling) it
  // cannot make, in request order.
  std::vector<std::string> skipped;
};

// Canonicalises the names, checks the weights, expands the expression (its AUs the model
// lacks are skipped and listed; explicit AUs the model lacks are a not_found error naming
// "aus.<name>"), maps ARKit names through ICT's table (a shape the model cannot make, or
// one with no AU, is skipped and listed), and sums weights per descriptor.
Expected<ResolvedRequest> resolve_request(const FaceModel& model, const FaceRequest& request);

}  // namespace pdeface
