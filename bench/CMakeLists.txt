find_package(benchmark REQUIRED)
add_executable(pdeface_core_bench core_bench.cpp bench_model.cpp)
target_compile_options(pdeface_core_bench PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface_core_bench PRIVATE pdeface_core benchmark::benchmark)
target_compile_definitions(pdeface_core_bench PRIVATE PDEFACE_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models")

# One face encoded every way, timed side by side (read by bench/side_by_side.sh).
add_executable(pdeface_encode_probe encode_probe.cpp)
target_compile_options(pdeface_encode_probe PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface_encode_probe PRIVATE pdeface_core)
target_compile_definitions(pdeface_encode_probe PRIVATE PDEFACE_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models")

# Whole requests in-process and over loopback, beside the Draco encode they contain.
add_executable(pdeface_server_bench server_bench.cpp bench_model.cpp)
target_compile_options(pdeface_server_bench PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface_server_bench PRIVATE pdeface_server_lib benchmark::benchmark)
target_compile_definitions(pdeface_server_bench PRIVATE PDEFACE_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models")
