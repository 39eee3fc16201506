// POST /v1/speak (declared in routes.h): text to speech with eSpeak NG (server/speech.h), and
// the lip-sync of the avatar profile's targets timed to it (core/rig/lip_sync.h). One JSON reply:
// the WAV as base64, TalkingHead's speakAudio timings (words, visemes; ms) and the animation as
// a glTF sampler over the targets it moves (LINEAR keys, key-major values).
#include <cmath>
#include <cstdio>

#include "core/export/gltf_writer.h"
#include "server/routes.h"
#include "server/sha256.h"
#include "server/speech.h"

namespace pdeface::server {

namespace {

using ojson = nlohmann::ordered_json;

// Weights and times in the reply: 4 decimals (1e-4 of a weight, 0.1 ms).
double round4(double v) { return std::round(v * 1e4) / 1e4; }

ojson animation_json(const WeightsAnimation& a, const std::vector<std::string>& names) {
  // Only the targets the speech moves: the others stay at 0.
  std::vector<size_t> cols;
  const size_t n = names.size(), keys = a.times.size();
  for (size_t c = 0; c < n; ++c) {
    for (size_t k = 0; k < keys; ++k) {
      if (a.values[k * n + c] != 0) {
        cols.push_back(c);
        break;
      }
    }
  }
  ojson targets = ojson::array(), times = ojson::array(), values = ojson::array();
  for (size_t c : cols) targets.push_back(names[c]);
  for (size_t k = 0; k < keys; ++k) {
    times.push_back(round4(a.times[k]));
    for (size_t c : cols) values.push_back(round4(a.values[k * n + c]));
  }
  return {{"name", a.name}, {"interpolation", "LINEAR"}, {"targets", targets}, {"times", times}, {"values", values}};
}

// The reply's memory at most: the samples, the WAV, its base64 and the body (60 s at 22,050 Hz).
constexpr size_t kSpeakWorkBytes = size_t(16) << 20;

}  // namespace

void post_speak(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  if (!hold_reply_bytes(ctx.replies, kSpeakWorkBytes + 48 * req.body.size(), ctx.work_wait)) {
    res.set_header("Retry-After", "1");
    return send_error(res, 503, "busy", "the work budget is taken by other requests; retry", "");
  }
  auto request = parse_speech_json(req.body);
  if (!request) return send_error(res, request.status());
  auto model = ctx.service->registry().find(request->model);
  if (!model) return send_error(res, model.status());
  auto plan = plan_avatar_profile((*model)->model, request->profile);
  if (!plan) return send_error(res, plan.status());
  auto speech = synthesize_speech(*request, speech_helper_path());
  if (!speech) {
    if (speech.status().code() == StatusCode::kInternal) ctx.log->error("POST /v1/speak: {}", speech.status().to_string());
    return send_error(res, speech.status());
  }
  std::vector<std::string> names;
  for (const RigTargetPlan& t : plan->rig.targets) names.push_back(t.name);
  LipSyncOptions options;
  // Blinks and gaze are a function of the text: the same request, the same reply.
  const std::string digest = sha256_hex(request->text);
  options.seed = std::stoull(digest.substr(0, 15), nullptr, 16);
  auto animation = lip_sync_animation(speech->track, names, options);
  if (!animation) return send_error(res, animation.status());
  const VisemeTimes visemes = track_visemes(speech->track);
  ojson words = ojson::array(), wtimes = ojson::array(), wdurations = ojson::array();
  for (const SpeechWord& w : speech->track.words) {
    words.push_back(w.text);
    wtimes.push_back(round4(w.start_s * 1000));
    wdurations.push_back(round4(w.duration_s * 1000));
  }
  ojson vtimes = ojson::array(), vdurations = ojson::array();
  for (size_t i = 0; i < visemes.visemes.size(); ++i) {
    vtimes.push_back(round4(visemes.times_ms[i]));
    vdurations.push_back(round4(visemes.durations_ms[i]));
  }
  ojson body = {{"model", (*model)->model.id},
                {"profile", avatar_profile_name(request->profile)},
                {"voice", request->voice},
                {"rate", request->rate},
                {"duration_s", round4(speech->track.duration_s)},
                {"audio", {{"content_type", "audio/wav"}, {"sample_rate", speech->sample_rate}, {"base64", nullptr}}},
                {"words", words},
                {"wtimes", wtimes},
                {"wdurations", wdurations},
                {"visemes", visemes.visemes},
                {"vtimes", vtimes},
                {"vdurations", vdurations},
                {"animation", animation_json(*animation, names)}};
  // The base64 audio is spliced into the dump rather than held in the parse tree as well.
  std::string text = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  const std::string marker = "\"base64\":null";
  const size_t at = text.find(marker);
  std::string audio = base64_encode(wav_bytes(speech->samples, speech->sample_rate));
  speech->samples = {};
  std::string out;
  out.reserve(text.size() + audio.size() + 4);
  out.append(text, 0, at).append("\"base64\":\"").append(audio).append("\"").append(text, at + marker.size());
  out += "\n";
  res.set_header("X-Speech-Duration", std::to_string(round4(speech->track.duration_s)));
  res.set_content(std::move(out), "application/json");
}

}  // namespace pdeface::server
