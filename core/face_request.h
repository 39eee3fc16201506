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
  // Raw AU names as the user wrote them ("AU12", "12", "L12") with weights; order kept for
  // error messages. Each weight must be finite and in [kMinWeight, kMaxWeight].
  std::vector<std::pair<std::string, double>> aus;
  std::string expression;          // empty, "neutral", or a name from expressions()
  double expression_weight = 1.0;  // in [kMinWeight, kMaxWeight]
};

struct ResolvedRequest {
  DescriptorWeights weights;                 // ascending descriptor index, no zero weights
  std::map<std::string, double> named;       // canonical descriptor name -> total weight
  std::vector<std::string> skipped;          // expression AUs this model has no descriptor for
};

// Canonicalises the names, checks the weights, expands the expression (its AUs the model
// lacks are skipped and listed; explicit AUs the model lacks are a not_found error naming
// "aus.<name>"), and sums weights per descriptor.
Expected<ResolvedRequest> resolve_request(const FaceModel& model, const FaceRequest& request);

}  // namespace pdeface
