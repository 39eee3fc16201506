// Replays every committed fuzz input (fuzz/corpus/<target>/ seeds and fuzz/regressions/<target>/
// crashes found) through the same entry points the fuzzers run (fuzz/fuzz_targets.h), in the
// ordinary build and under scripts/sanitize.sh. An entry point aborts on a broken property,
// so a regression fails here even without libFuzzer.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz/fuzz_targets.h"

namespace {

namespace fs = std::filesystem;
using Entry = int (*)(const uint8_t*, size_t);

// Runs every file of fuzz/<kind>/<target>/; returns how many ran.
int replay(const std::string& target, Entry entry) {
  int n = 0;
  for (const char* kind : {"corpus", "regressions"}) {
    const fs::path dir = fs::path(PDEFACE_FUZZ_DIR) / kind / target;
    if (!fs::is_directory(dir)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.is_regular_file()) files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      SCOPED_TRACE(f.string());
      std::ifstream in(f, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      EXPECT_EQ(entry(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), 0);
      ++n;
    }
  }
  return n;
}

TEST(FuzzReplay, ModelPdefCorpusAndCrashes) { EXPECT_GT(replay("model_pdef", pdeface::fuzz::model_pdef), 0); }
TEST(FuzzReplay, ModelJsonCorpusAndCrashes) { EXPECT_GT(replay("model_json", pdeface::fuzz::model_json), 0); }
TEST(FuzzReplay, AvatarCorpusAndCrashes) { EXPECT_GT(replay("avatar", pdeface::fuzz::avatar), 0); }
TEST(FuzzReplay, ObjCorpusAndCrashes) { EXPECT_GT(replay("obj", pdeface::fuzz::obj), 0); }
TEST(FuzzReplay, RequestCorpusAndCrashes) { EXPECT_GT(replay("request", pdeface::fuzz::request), 0); }
TEST(FuzzReplay, SpeechCorpusAndCrashes) { EXPECT_GT(replay("speech", pdeface::fuzz::speech), 0); }

}  // namespace
