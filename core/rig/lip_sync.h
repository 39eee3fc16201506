// Lip-sync: a phoneme track with timings (eSpeak NG's, server/speech.h) to the weights of the
// avatar profile's targets (core/rig/avatar_profile.h): phoneme -> Oculus viseme -> a weight curve
// per viseme with coarticulation, plus blinks and small gaze moves while speaking.
//
// Coarticulation (after Cohen and Massaro's dominance model, "Modeling coarticulation in
// synthetic visual speech", 1993): each phoneme i of the track has a dominance
// D_i(t) = exp(-((t - c_i) / s_i)^2) about its centre c_i with s_i = 0.6 x its duration + 20 ms;
// a viseme's weight at t is the sum of its phonemes' dominances over the sum of all of them,
// so neighbouring visemes blend into each other (no step) and the weights sum to 1 (silence's
// share moves nothing). Sampled at `fps` as LINEAR keys.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/export/gltf_writer.h"

namespace pdeface {

struct SpeechPhoneme {
  double start_s = 0;  // its start in the audio, seconds; a phoneme ends where the next starts
  std::string name;    // eSpeak NG's mnemonic ("h", "@", "oU", "_:" for a pause)
};
struct SpeechWord {
  double start_s = 0, duration_s = 0;
  std::string text;
};
struct SpeechTrack {
  std::vector<SpeechPhoneme> phonemes;  // ascending start
  std::vector<SpeechWord> words;
  double duration_s = 0;  // of the audio
};

// The Oculus viseme ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E",
// "I", "O", "U") of one eSpeak NG phoneme (English mnemonics; an unknown one by its first
// letter, else "sil"). The table is in proto/avatar-profiles.md.
const char* viseme_of_phoneme(std::string_view phoneme);

// The visemes of a track, merged where neighbours agree: TalkingHead's speakAudio form (ms).
struct VisemeTimes {
  std::vector<std::string> visemes;  // without the "viseme_" prefix
  std::vector<double> times_ms, durations_ms;
};
VisemeTimes track_visemes(const SpeechTrack& track);

struct LipSyncOptions {
  double fps = 30;               // keys a second (1..120)
  double blink_every_s = 3.5;    // mean interval; each interval varies by +-40 % (seeded)
  double gaze_every_s = 1.6;     // mean interval of the small gaze moves
  double gaze_weight = 0.12;     // largest eyeLook weight of a move (about 3.6 degrees)
  uint64_t seed = 1;             // blinks and gaze are a deterministic function of it
};

// The animation of `targets` (names as the profile's; those it does not drive stay 0): the
// viseme_* targets, eyeBlinkLeft / eyeBlinkRight and the eight eyeLook* targets. Keys from 0 to
// the track's end (at least two). The track's phonemes must ascend (invalid_argument "phonemes").
Expected<WeightsAnimation> lip_sync_animation(const SpeechTrack& track, const std::vector<std::string>& targets,
                                              const LipSyncOptions& options = {});

// A RIFF WAVE file of mono 16-bit PCM at `rate` samples a second.
std::string wav_bytes(const std::vector<int16_t>& samples, int rate);

}  // namespace pdeface
