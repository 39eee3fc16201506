// Synthetic models for tests, benchmarks and demos, built from analytic shapes through the
// same Fourier fit as real data. Units: metres.
#pragma once

#include "core/model/face_model.h"

namespace pdeface {

// The thesis's four-curve cylinder (figures 3-3, 3-4): one patch, four circles of radius
// `radius` at heights 0, h/3, 2h/3, h (periodic closure, N = 1).
FaceModel make_cylinder_model(double radius = 0.05, double height = 0.1, double smoothing = 1.0);

// A six-patch object of revolution (figures 3-5, 3-6): 19 circles whose radius varies
// along the axis like a vase (periodic closure).
FaceModel make_six_patch_model(int modes = 4, double smoothing = 1.0);

// An analytic head: 31 curves forehead to chin (reflect closure), an ellipsoidal front with a
// nose, brows, cheeks and lips, 24 cm tall, facing +z, nose tip near the origin; plus
// descriptors AU1, AU2, AU4, AU6, AU9, AU12, L12, R12, AU15, AU17 made by displacing the
// shape's samples. For tests and for running the service without fitted models.
FaceModel make_analytic_head_model(int modes = 5, int samples_per_curve = 37, double smoothing = 1.0);

// The analytic head with a mouth opening (format v2): shared curve 15 split, its lower margin a
// copy of it (closed at weight 0), one opening "mouth" for v in (1.0, 2.1), and a descriptor
// "open" that lowers the lower margin by 3 mm * sin^2 v (welded outside the opening at the
// mean), plus the head's own descriptors.
FaceModel make_opening_model();

}  // namespace pdeface
