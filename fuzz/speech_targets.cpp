// Fuzz entry point for POST /v1/speak's body parser (server/speech.h parse_speech_json).
#include <string>
#include <string_view>

#include "fuzz/fuzz_check.h"
#include "fuzz/fuzz_targets.h"
#include "server/speech.h"

namespace pdeface::fuzz {

int speech(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto req = server::parse_speech_json(text);
  if (!req) {
    PDEFACE_FUZZ_CHECK(!req.status().message().empty());
    PDEFACE_FUZZ_CHECK(!req.status().field().empty());
    return 0;
  }
  // What reaches eSpeak NG: bounded, printable text; a voice name that cannot name a path.
  PDEFACE_FUZZ_CHECK(!req->text.empty() && req->text.size() <= server::kMaxSpeechTextBytes);
  for (const char c : req->text) {
    const auto u = static_cast<unsigned char>(c);
    PDEFACE_FUZZ_CHECK(u >= 0x20 || c == '\n' || c == '\t');
    PDEFACE_FUZZ_CHECK(u != 0x7f);
  }
  PDEFACE_FUZZ_CHECK(!req->voice.empty() && req->voice.size() <= 40);
  for (const char c : req->voice) PDEFACE_FUZZ_CHECK(c != '/' && c != '.' && c != ' ');
  PDEFACE_FUZZ_CHECK(req->rate >= 80 && req->rate <= 450);
  return 0;
}

}  // namespace pdeface::fuzz
