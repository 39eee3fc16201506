// A face request in model-independent terms (AU names, an expression, weights) and its
// resolution against one model into descriptor weights. Shared by the CLI and the server.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/model/face_model.h"
#include "core/model/gaze.h"
#include "core/base/status.h"

namespace pdeface {

struct FaceRequest {
  // Raw AU names as the user wrote them ("AU12", "12", "L12", or ARKit / ICT shape names
  // such as "mouthSmileLeft", "mouthSmile_L", see core/model/arkit.h) with weights; order kept for
  // error messages. Each weight must be finite and in [kMinWeight, kMaxWeight].
  std::vector<std::pair<std::string, double>> aus;
  std::string expression;          // empty, "neutral", or a name from expressions()
  double expression_weight = 1.0;  // in [kMinWeight, kMaxWeight]
};

struct ResolvedRequest {
  DescriptorWeights weights;                 // ascending descriptor index, no zero weights
  std::map<std::string, double> named;       // canonical descriptor name -> total weight
  // Names this model lacks, in request order, once each: expression AUs and FACS AUs it has
  // no descriptor for, ARKit shapes (ARKit spelling) it cannot make or that have no AU,
  // tracker channels (HeadYaw). Listed whatever their weight.
  std::vector<std::string> skipped;
};

// Canonicalises the names, checks the weights, expands the expression, maps ARKit names
// through ICT's table and sums weights per descriptor. One policy for names the model lacks:
// an expression's AU, a FACS AU (AU23), an ARKit shape it cannot make or one with no AU
// (eyeLookUpLeft), a tracker channel (HeadYaw) is skipped and listed in `skipped`. Errors
// name "aus.<name>": a name that is none of these (invalid_argument), an AU number FACS does
// not have (AU99, not_found), a weight that is not finite or not in [0, 1] (tracker channels
// need only be finite).
Expected<ResolvedRequest> resolve_request(const FaceModel& model, const FaceRequest& request);

// resolve_request with the rule of every face path (the service, the CLI's synth, the page's
// wasm engine): explicit AUs naming one descriptor more than once ("AU12:1,AU12:1",
// "AU12,L12") add up, and that sum must be in [0, 1] too (out_of_range naming
// "aus.<descriptor>"); an expression's AUs may still add to them.
Expected<ResolvedRequest> resolve_face(const FaceModel& model, const FaceRequest& request);

// For avatar requests (part=avatar): takes the gaze names (AU61-AU64, L61.., eyeLook*; core/model/gaze.h)
// out of `request` and sums them at their weights into *gaze; the rest is returned for
// resolve_face. Each weight is checked as resolve_request checks one (field "aus.<name>"), and
// each eye's sum per direction must stay in [0, 1] (out_of_range naming the name that passes it).
// A face-only request leaves gaze names to resolve_request (AU61 is no descriptor: an error).
Expected<FaceRequest> take_gaze(const FaceRequest& request, Gaze* gaze);

}  // namespace pdeface
