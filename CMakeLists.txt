cmake_minimum_required(VERSION 3.25)
project(pdeface VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(PDEFACE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PDEFACE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PDEFACE_FUZZ "Build the libFuzzer targets in fuzz/ (clang only)" OFF)

# The WebAssembly build (scripts/cmake_configure.sh wasm: this tree with emscripten's
# toolchain file) compiles only what the page needs of core/, and nothing else.
if(EMSCRIPTEN)
  set(PDEFACE_WARNINGS -Wall -Wextra -Wshadow)
  set(PDEFACE_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
  add_subdirectory(clients/web/engine)
  return()
endif()

# Every dependency is a Debian package found on the system; nothing is downloaded.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(draco REQUIRED)
find_package(ZLIB REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

if(PDEFACE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(PDEFACE_WARNINGS -Wall -Wextra -Wshadow)
set(PDEFACE_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(core)
add_subdirectory(fit)
add_subdirectory(server)
add_subdirectory(cli)
add_subdirectory(clients/loadtest)
add_subdirectory(bench)

if(PDEFACE_FUZZ)
  add_subdirectory(fuzz)
endif()

if(PDEFACE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
