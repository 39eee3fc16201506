// write_file_atomic (core/formats/model_io.h), which the CLI and the fit tool write models with:
// a reader sees the old file or the new one, never a mix, and a failed write leaves the old
// file and no temporary behind.
#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include <unistd.h>

#include <gtest/gtest.h>

#include "core/formats/model_io.h"

namespace pdeface {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("pdeface-atomic-" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(AtomicWrite, ReadersSeeTheOldOrTheNewFileNeverAMix) {
  const fs::path dir = scratch("readers");
  const fs::path file = dir / "model.pdef";
  const std::string a(1 << 20, 'a'), b((1 << 20) + 4096, 'b');
  ASSERT_TRUE(write_file_atomic(file.string(), a).is_ok());
  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, torn{0};
  std::thread reader([&] {
    while (!done) {
      const std::string got = slurp(file);
      if (got != a && got != b) ++torn;
      ++reads;
    }
  });
  for (int i = 0; i < 60; ++i) ASSERT_TRUE(write_file_atomic(file.string(), i % 2 ? a : b).is_ok());
  done = true;
  reader.join();
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(torn.load(), 0);
  // No temporary files are left beside it.
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path() == file ? 0 : 1;
  EXPECT_EQ(entries, 0);
}

TEST(AtomicWrite, AFailedWriteKeepsTheOldFileAndLeavesNoTemporary) {
  const fs::path dir = scratch("failure");
  // The target is a non-empty directory: the final rename fails.
  const fs::path target = dir / "occupied";
  fs::create_directories(target / "inside");
  const Status s = write_file_atomic(target.string(), "new bytes");
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_TRUE(fs::is_directory(target / "inside"));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path() == target ? 0 : 1;
  EXPECT_EQ(entries, 0) << "a temporary file was left behind";
  // A directory that does not exist: an error naming the path, nothing created.
  const Status missing = write_file_atomic((dir / "no" / "such" / "m.pdef").string(), "x");
  EXPECT_FALSE(missing.is_ok());
  EXPECT_NE(missing.to_string().find("m.pdef"), std::string::npos);
}

}  // namespace
}  // namespace pdeface
