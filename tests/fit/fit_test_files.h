// Files of the fit tests: a fresh folder per test under PDEFACE_TEST_TMP, and writing a text.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace pdeface::fit::testing {

// PDEFACE_TEST_TMP/<test name>, emptied: ctest runs the tests in parallel, and each writes its
// own config.json and meshes.
inline std::string temp_dir() {
  const std::filesystem::path d = std::filesystem::path(PDEFACE_TEST_TMP) /
                                  ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

inline void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

}  // namespace pdeface::fit::testing
