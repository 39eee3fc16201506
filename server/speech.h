// POST /v1/speak in service terms: the request from its JSON body, and the speech itself from
// eSpeak NG through pdeface-espeak (server/espeak_main.cpp), a subprocess started without a
// shell, fed the text on stdin, killed past a timeout.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/rig/avatar_profile.h"
#include "core/rig/lip_sync.h"
#include "core/base/status.h"

namespace pdeface::server {

// The longest text spoken (UTF-8 bytes): about half a minute of speech at the default rate.
inline constexpr size_t kMaxSpeechTextBytes = 500;
// The longest a synthesis may take before it is killed (eSpeak NG speaks the longest text in
// well under a second).
inline constexpr std::chrono::milliseconds kSpeechTimeout{10000};

struct SpeechRequest {
  std::string text;            // 1..kMaxSpeechTextBytes, UTF-8, no control characters but \n and \t
  std::string voice = "en-us";  // an eSpeak NG voice name: [A-Za-z0-9_+-], 1..40 bytes
  int rate = 165;              // words a minute, 80..450
  std::string model;           // empty: the default model
  AvatarProfile profile = AvatarProfile::kTalkingHead;  // whose target names the animation uses
};

// {"text", "voice"?, "rate"?, "model"?, "profile"?}: strict, errors name the field.
Expected<SpeechRequest> parse_speech_json(std::string_view body);

struct Speech {
  SpeechTrack track;
  std::vector<int16_t> samples;
  int sample_rate = 0;
};

// Runs `helper` (the pdeface-espeak executable) for the request. Errors: not_found naming
// "voice" (eSpeak NG has no such voice), out_of_range naming "text" (the audio would pass
// 60 s), internal (no helper, a failure or the timeout).
Expected<Speech> synthesize_speech(const SpeechRequest& request, const std::string& helper,
                                   std::chrono::milliseconds timeout = kSpeechTimeout);

// pdeface-espeak beside the running executable (/proc/self/exe), or $PDEFACE_ESPEAK.
std::string speech_helper_path();

}  // namespace pdeface::server
