# pdeface_core: the pure engine (numbers in, meshes and bytes out). No sockets, no logging.
add_library(pdeface_core STATIC
  action_units.cpp
  animation.cpp
  arkit.cpp
  avatar.cpp
  avatar_rig.cpp
  avatar_profile.cpp
  avatar_io.cpp
  face_mesh.cpp
  face_model.cpp
  face_request.cpp
  fourier_curve.cpp
  gaze.cpp
  gltf_writer.cpp
  lip_sync.cpp
  model_io.cpp
  model_facts.cpp
  obj_writer.cpp
  pde_patch.cpp
  rig.cpp
  status.cpp
  synthetic_models.cpp
  tessellate.cpp
  wire_values.cpp
)
target_include_directories(pdeface_core PUBLIC ${PDEFACE_SOURCE_DIR})
target_compile_options(pdeface_core PRIVATE ${PDEFACE_WARNINGS})
# draco/io headers include <Eigen/Geometry>; Eigen comes first so both resolve.
target_link_libraries(pdeface_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json draco::draco ZLIB::ZLIB
  meshoptimizer::meshoptimizer)
set_target_properties(pdeface_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
