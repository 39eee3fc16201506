# pdeface-loadtest: a load generator and reply checker for a running pdeface-server.
find_package(Threads REQUIRED)
add_executable(pdeface-loadtest main.cpp glb_check.cpp)
target_include_directories(pdeface-loadtest PRIVATE ${PDEFACE_SOURCE_DIR})
target_compile_options(pdeface-loadtest PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface-loadtest PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json draco::draco meshoptimizer::meshoptimizer Eigen3::Eigen Threads::Threads)
