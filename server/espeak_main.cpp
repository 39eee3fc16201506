// pdeface-espeak: text to speech with its timings, for POST /v1/speak (server/speech.h runs
// it as a subprocess, never through a shell, with a timeout). eSpeak NG's library reports each
// word and phoneme with its time in the audio (espeakEVENT_WORD / espeakEVENT_PHONEME), which
// the espeak-ng command line does not print without an MBROLA voice.
//   usage: pdeface-espeak VOICE RATE < text      (RATE in words a minute, 80..450)
// stdout, in this order:
//   "pdeface-espeak 1\n" "rate <samples a second>\n"
//   "W <ms> <text position (1-based, characters)> <length>\n" per word
//   "P <ms> <eSpeak phoneme name>\n" per phoneme
//   "samples <n>\n" then n little-endian int16 samples (mono)
// Exit status: 0 ok, 2 usage, 3 unknown voice, 4 synthesis failed, 5 audio past kMaxSeconds (60 s).
#include <espeak-ng/speak_lib.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

namespace {

constexpr int kMaxSeconds = 60;
constexpr size_t kMaxTextBytes = 1 << 16;

struct Output {
  int rate = 22050;
  std::vector<int16_t> samples;
  std::string events;
  bool too_long = false;
};
Output g_out;

int on_synth(short* wav, int count, espeak_EVENT* ev) {
  if (wav && count > 0) g_out.samples.insert(g_out.samples.end(), wav, wav + count);
  for (; ev && ev->type != espeakEVENT_LIST_TERMINATED; ++ev) {
    char line[96];
    if (ev->type == espeakEVENT_WORD) {
      std::snprintf(line, sizeof line, "W %d %d %d\n", ev->audio_position, ev->text_position, ev->length);
      g_out.events += line;
    } else if (ev->type == espeakEVENT_PHONEME) {
      char name[9] = {0};
      std::memcpy(name, ev->id.string, 8);
      for (char& c : name) {
        if (c == ' ' || c == '\n') c = '_';
      }
      std::snprintf(line, sizeof line, "P %d %s\n", ev->audio_position, name);
      g_out.events += line;
    }
  }
  if (g_out.samples.size() > size_t(kMaxSeconds) * size_t(g_out.rate)) {
    g_out.too_long = true;
    return 1;  // abort the synthesis
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: pdeface-espeak VOICE RATE < text\n");
    return 2;
  }
  const int wpm = std::atoi(argv[2]);
  if (wpm < 80 || wpm > 450) return 2;
  std::string text((std::istreambuf_iterator<char>(std::cin)), std::istreambuf_iterator<char>());
  if (text.size() > kMaxTextBytes) return 2;
  const int rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr,
                                     espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_DONT_EXIT);
  if (rate <= 0) return 4;
  g_out.rate = rate;
  espeak_SetSynthCallback(on_synth);
  if (espeak_SetVoiceByName(argv[1]) != EE_OK) return 3;
  espeak_SetParameter(espeakRATE, wpm, 0);
  if (espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, nullptr, nullptr) != EE_OK) {
    return 4;
  }
  espeak_Synchronize();
  if (g_out.too_long) return 5;
  std::printf("pdeface-espeak 1\nrate %d\n%ssamples %zu\n", g_out.rate, g_out.events.c_str(), g_out.samples.size());
  std::fflush(stdout);
  std::fwrite(g_out.samples.data(), 2, g_out.samples.size(), stdout);
  std::fflush(stdout);
  espeak_Terminate();
  return 0;
}
