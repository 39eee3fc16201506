# pdeface_core: the pure engine (numbers in, meshes and bytes out). No sockets, no logging.
add_library(pdeface_core STATIC
  avatar/avatar.cpp
  base/status.cpp
  export/avatar_scene.cpp
  export/gltf_writer.cpp
  export/obj_writer.cpp
  formats/avatar_io.cpp
  formats/model_io.cpp
  math/fourier_curve.cpp
  math/pde_patch.cpp
  model/action_units.cpp
  model/arkit.cpp
  model/face_model.cpp
  model/gaze.cpp
  model/model_facts.cpp
  model/model_names.cpp
  model/synthetic_models.cpp
  request/face_mesh.cpp
  request/face_request.cpp
  request/wire_values.cpp
  rig/animation.cpp
  rig/avatar_profile.cpp
  rig/avatar_rig.cpp
  rig/lip_sync.cpp
  rig/rig.cpp
  surface/tessellate.cpp
  surface/surface_stencil.cpp
)
target_include_directories(pdeface_core PUBLIC ${PDEFACE_SOURCE_DIR})
target_compile_options(pdeface_core PRIVATE ${PDEFACE_WARNINGS})
# draco/io headers include <Eigen/Geometry>; Eigen comes first so both resolve.
target_link_libraries(pdeface_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json draco::draco ZLIB::ZLIB
  meshoptimizer::meshoptimizer)
set_target_properties(pdeface_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
