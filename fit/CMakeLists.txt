# pdeface_fit: fitting PDE face models from scans and measuring them. Reads files;
# core stays free of file access beyond its model I/O. libpng writes the report's renders.
find_package(PNG REQUIRED)
add_library(pdeface_fit STATIC
  avatar_build.cpp
  bands.cpp
  curve_extraction.cpp
  curve_openings.cpp
  curve_selection.cpp
  face_metrics.cpp
  fit_config.cpp
  fit_config_layout.cpp
  fit_model.cpp
  mesh_bvh.cpp
  obj_reader.cpp
  people.cpp
  preprocess.cpp
  render.cpp
  report.cpp
  report_figures.cpp
  report_json.cpp
  report_markdown.cpp
  report_measures.cpp
  surface_distance.cpp
  surface_fit.cpp
  svg_plot.cpp
)
target_include_directories(pdeface_fit PUBLIC ${PDEFACE_SOURCE_DIR})
target_compile_options(pdeface_fit PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface_fit PUBLIC pdeface_core Eigen3::Eigen nlohmann_json::nlohmann_json ZLIB::ZLIB
                      PRIVATE PNG::PNG)
