# pdeface_server_lib: the HTTP service as a library (service layer + httplib adapter), tested
# in-process by tests/server/. pdeface-server: main, which only wires it and handles signals.
find_package(OpenSSL REQUIRED)  # SHA-256 for model checksums and ETags (httplib links it anyway)

add_library(pdeface_server_lib STATIC
  access_log.cpp
  connection_pool.cpp
  content_coding.cpp
  face_service.cpp
  front_stream.cpp
  http_errors.cpp
  http_front.cpp
  http_server.cpp
  memory_trimmer.cpp
  metrics.cpp
  model_registry.cpp
  model_reload.cpp
  request_head.cpp
  rig_request.cpp
  rig_routes.cpp
  rig_service.cpp
  routes.cpp
  speak_routes.cpp
  speech.cpp
  sha256.cpp
  storage_report.cpp
  synthesis_request.cpp
)
target_include_directories(pdeface_server_lib PUBLIC ${PDEFACE_SOURCE_DIR})
target_compile_options(pdeface_server_lib PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface_server_lib
  PUBLIC pdeface_core PkgConfig::HTTPLIB spdlog::spdlog nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto ZLIB::ZLIB)
# Where the bundled models and the web client live in the source tree (main also looks
# beside the executable, so an installed or moved build still finds them).
target_compile_definitions(pdeface_server_lib PUBLIC
  PDEFACE_SOURCE_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models"
  PDEFACE_SOURCE_WEB_ROOT="${PDEFACE_SOURCE_DIR}/clients/web"
  PDEFACE_SOURCE_OPENAPI="${PDEFACE_SOURCE_DIR}/proto/openapi.yaml")

add_executable(pdeface-server main.cpp)
target_compile_options(pdeface-server PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface-server PRIVATE pdeface_server_lib CLI11::CLI11)

# The speech helper POST /v1/speak runs (server/speech.h): eSpeak NG's library, which reports
# phonemes with their times; installed beside pdeface-server.
pkg_check_modules(ESPEAK_NG REQUIRED IMPORTED_TARGET espeak-ng)
add_executable(pdeface-espeak espeak_main.cpp)
target_compile_options(pdeface-espeak PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface-espeak PRIVATE PkgConfig::ESPEAK_NG)
add_dependencies(pdeface-server pdeface-espeak)
