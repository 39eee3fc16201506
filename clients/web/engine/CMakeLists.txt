# pdeface_wasm: core's loader, request resolution, solver and build_mesh as a WebAssembly
# module for the web page (clients/web/js/local_engine.js). Configured by
# scripts/cmake_configure.sh wasm (build-wasm/, Debian's emscripten); writes
# pdeface_wasm.js and pdeface_wasm.wasm into clients/web/wasm/, which pdeface-server serves
# from its web root. No Draco, glTF writer, meshoptimizer or server code: only these sources
# (avatar.cpp and avatar_io.cpp: the avatar companion file and assemble_avatar).
set(PDEFACE_WASM_CORE_SOURCES
  base/status.cpp math/fourier_curve.cpp math/pde_patch.cpp
  model/action_units.cpp model/arkit.cpp model/face_model.cpp model/gaze.cpp model/model_names.cpp
  surface/tessellate.cpp surface/surface_stencil.cpp avatar/avatar.cpp formats/model_io.cpp formats/avatar_io.cpp
  request/face_request.cpp)
list(TRANSFORM PDEFACE_WASM_CORE_SOURCES PREPEND ${PDEFACE_SOURCE_DIR}/core/)

set(PDEFACE_WASM_OUTPUT_DIR ${PDEFACE_SOURCE_DIR}/clients/web/wasm CACHE PATH
  "Where pdeface_wasm.js and pdeface_wasm.wasm are written (the web root's wasm/)")
set(PDEFACE_EIGEN_INCLUDE_DIR /usr/include/eigen3 CACHE PATH "Eigen's headers (Debian's libeigen3-dev)")
set(PDEFACE_NLOHMANN_INCLUDE_DIR /usr/include/nlohmann CACHE PATH "nlohmann/json's headers (nlohmann-json3-dev)")
if(NOT EXISTS ${PDEFACE_EIGEN_INCLUDE_DIR}/Eigen/Core OR NOT EXISTS ${PDEFACE_NLOHMANN_INCLUDE_DIR}/json.hpp)
  message(FATAL_ERROR "pdeface_wasm needs Eigen (${PDEFACE_EIGEN_INCLUDE_DIR}) and nlohmann/json "
                      "(${PDEFACE_NLOHMANN_INCLUDE_DIR}): apt-get install libeigen3-dev nlohmann-json3-dev")
endif()
# model_io.cpp includes <nlohmann/json.hpp>: give the compiler that directory alone, never the
# host's /usr/include (its libc headers are not emscripten's).
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/include)
file(CREATE_LINK ${PDEFACE_NLOHMANN_INCLUDE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/include/nlohmann SYMBOLIC)

add_executable(pdeface_wasm pdeface_wasm.cpp zlib_shim.cpp ${PDEFACE_WASM_CORE_SOURCES})
target_include_directories(pdeface_wasm PRIVATE ${PDEFACE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/zlib)
target_include_directories(pdeface_wasm SYSTEM PRIVATE ${PDEFACE_EIGEN_INCLUDE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/include)
target_compile_options(pdeface_wasm PRIVATE ${PDEFACE_WARNINGS} -O2)
# An ES module exporting a factory (createPdefaceEngine), for the web only (emscripten's node
# loader trips on node 20's fetch); the heap grows as grids need; no file system.
set(PDEFACE_WASM_EXPORTS
  _pdeface_open _pdeface_close _pdeface_error_code _pdeface_error_message _pdeface_error_field
  _pdeface_model_info _pdeface_set_resolution _pdeface_solve _pdeface_vertex_count _pdeface_positions
  _pdeface_normals _pdeface_index_count _pdeface_indices _pdeface_indices_changed _pdeface_grid_rows
  _pdeface_grid_cols _pdeface_skipped _pdeface_openings
  _pdeface_open_avatar _pdeface_has_avatar _pdeface_assemble_avatar _pdeface_avatar_part_count _pdeface_avatar_parts
  _pdeface_avatar_indices_changed _pdeface_avatar_vertex_count _pdeface_avatar_positions _pdeface_avatar_normals
  _pdeface_avatar_uv_count _pdeface_avatar_uvs _pdeface_avatar_index_count _pdeface_avatar_indices _malloc _free)
list(JOIN PDEFACE_WASM_EXPORTS "," PDEFACE_WASM_EXPORT_LIST)
target_link_options(pdeface_wasm PRIVATE -O2
  -sENVIRONMENT=web -sMODULARIZE=1 -sEXPORT_ES6=1 -sEXPORT_NAME=createPdefaceEngine
  -sALLOW_MEMORY_GROWTH=1 -sFILESYSTEM=0 -sINCOMING_MODULE_JS_API=inflate,locateFile,print,printErr
  -sEXPORTED_FUNCTIONS=${PDEFACE_WASM_EXPORT_LIST}
  -sEXPORTED_RUNTIME_METHODS=UTF8ToString,stringToUTF8,lengthBytesUTF8,HEAPU8,HEAPF32,HEAPF64,HEAPU32)
set_target_properties(pdeface_wasm PROPERTIES SUFFIX ".js" RUNTIME_OUTPUT_DIRECTORY ${PDEFACE_WASM_OUTPUT_DIR})
