#include "core/rig/lip_sync.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace pdeface {

namespace {

struct PhonemeViseme {
  const char* phoneme;
  const char* viseme;
};

// eSpeak NG's English phoneme mnemonics (espeak-ng docs/phonemes.md) to Oculus visemes (the
// Oculus Lipsync viseme reference's example phonemes for each).
constexpr PhonemeViseme kTable[] = {
    {"p", "PP"},   {"b", "PP"},   {"m", "PP"},   {"f", "FF"},   {"v", "FF"},  {"T", "TH"},  {"D", "TH"},
    {"t", "DD"},   {"d", "DD"},   {"t#", "DD"},  {"k", "kk"},   {"g", "kk"},  {"N", "kk"},  {"h", "kk"},
    {"x", "kk"},   {"?", "kk"},   {"tS", "CH"},  {"dZ", "CH"},  {"S", "CH"},  {"Z", "CH"},  {"s", "SS"},
    {"z", "SS"},   {"n", "nn"},   {"n-", "nn"},  {"l", "nn"},   {"l/", "nn"}, {"@L", "nn"}, {"r", "RR"},
    {"r-", "RR"},  {"3", "RR"},   {"3:", "RR"},  {"a", "aa"},   {"A:", "aa"}, {"A@", "aa"}, {"aI", "aa"},
    {"aU", "aa"},  {"a#", "aa"},  {"V", "aa"},   {"E", "E"},    {"e@", "E"},  {"eI", "E"},  {"@", "E"},
    {"@2", "E"},   {"@5", "E"},   {"I", "I"},    {"i:", "I"},   {"i", "I"},   {"I@", "I"},  {"I2", "I"},
    {"j", "I"},    {"0", "O"},    {"O:", "O"},   {"O@", "O"},   {"oU", "O"},  {"OI", "O"},  {"o", "O"},
    {"U", "U"},    {"u:", "U"},   {"U@", "U"},   {"w", "U"},
};

bool is_pause(std::string_view p) { return p.empty() || p[0] == '_'; }

// Deterministic [0, 1) numbers (SplitMix64).
struct Random {
  uint64_t state;
  double next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return double((z ^ (z >> 31)) >> 11) / double(1ull << 53);
  }
};

// A blink's closure at `dt` seconds after it starts: 70 ms closing, 30 ms closed, 120 ms opening.
double blink_at(double dt) {
  if (dt < 0 || dt > 0.22) return 0;
  if (dt < 0.07) return dt / 0.07;
  if (dt < 0.10) return 1;
  return 1 - (dt - 0.10) / 0.12;
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

}  // namespace

const char* viseme_of_phoneme(std::string_view phoneme) {
  if (is_pause(phoneme)) return "sil";
  for (const PhonemeViseme& e : kTable) {
    if (phoneme == e.phoneme) return e.viseme;
  }
  // Stress and length marks, or a variant: the longest listed prefix.
  const char* best = "sil";
  size_t len = 0;
  for (const PhonemeViseme& e : kTable) {
    const std::string_view p = e.phoneme;
    if (p.size() > len && phoneme.substr(0, p.size()) == p) {
      best = e.viseme;
      len = p.size();
    }
  }
  return best;
}

VisemeTimes track_visemes(const SpeechTrack& track) {
  VisemeTimes out;
  for (size_t i = 0; i < track.phonemes.size(); ++i) {
    const double start = track.phonemes[i].start_s;
    const double end = i + 1 < track.phonemes.size() ? track.phonemes[i + 1].start_s : track.duration_s;
    const std::string v = viseme_of_phoneme(track.phonemes[i].name);
    if (!out.visemes.empty() && out.visemes.back() == v) {
      out.durations_ms.back() = end * 1000 - out.times_ms.back();
      continue;
    }
    out.visemes.push_back(v);
    out.times_ms.push_back(start * 1000);
    out.durations_ms.push_back(std::max(0.0, end - start) * 1000);
  }
  return out;
}

Expected<WeightsAnimation> lip_sync_animation(const SpeechTrack& track, const std::vector<std::string>& targets,
                                              const LipSyncOptions& options) {
  if (!(options.fps >= 1 && options.fps <= 120)) return invalid_argument("must be within 1..120", "fps");
  for (size_t i = 1; i < track.phonemes.size(); ++i) {
    if (!(track.phonemes[i].start_s >= track.phonemes[i - 1].start_s)) {
      return invalid_argument("phonemes must ascend in time", "phonemes");
    }
  }
  std::map<std::string, size_t> column;
  for (size_t c = 0; c < targets.size(); ++c) column.emplace(targets[c], c);
  auto col = [&](const std::string& name) -> long {
    auto it = column.find(name);
    return it == column.end() ? -1 : long(it->second);
  };
  // Each phoneme: centre, width, viseme column.
  struct Dominance {
    double centre, width;
    long target;
  };
  std::vector<Dominance> dom;
  for (size_t i = 0; i < track.phonemes.size(); ++i) {
    const double start = track.phonemes[i].start_s;
    const double end = i + 1 < track.phonemes.size() ? track.phonemes[i + 1].start_s : track.duration_s;
    const double d = std::max(0.0, end - start);
    dom.push_back({0.5 * (start + end), 0.6 * d + 0.02,
                   col(std::string("viseme_") + viseme_of_phoneme(track.phonemes[i].name))});
  }
  // Blinks and gaze moves: start times drawn once.
  Random rnd{options.seed};
  std::vector<double> blinks;
  for (double t = 0.3 + rnd.next() * options.blink_every_s; t < track.duration_s;
       t += options.blink_every_s * (0.6 + 0.8 * rnd.next())) {
    blinks.push_back(t);
  }
  struct GazeMove {
    double start, yaw, pitch;  // yaw > 0: towards the subject's left; weights
  };
  std::vector<GazeMove> gaze = {{0, 0, 0}};
  for (double t = options.gaze_every_s * (0.5 + rnd.next()); t < track.duration_s;
       t += options.gaze_every_s * (0.6 + 0.8 * rnd.next())) {
    gaze.push_back({t, options.gaze_weight * (2 * rnd.next() - 1), options.gaze_weight * (2 * rnd.next() - 1)});
  }
  const long blink_l = col("eyeBlinkLeft"), blink_r = col("eyeBlinkRight");
  const long out_l = col("eyeLookOutLeft"), in_l = col("eyeLookInLeft"), in_r = col("eyeLookInRight"),
             out_r = col("eyeLookOutRight"), up_l = col("eyeLookUpLeft"), up_r = col("eyeLookUpRight"),
             down_l = col("eyeLookDownLeft"), down_r = col("eyeLookDownRight");
  WeightsAnimation a;
  a.name = "speech";
  const size_t keys = std::max<size_t>(2, size_t(std::ceil(track.duration_s * options.fps)) + 1);
  a.values.assign(keys * targets.size(), 0.0f);
  for (size_t k = 0; k < keys; ++k) {
    const double t = double(k) / options.fps;
    a.times.push_back(float(t));
    float* row = &a.values[k * targets.size()];
    double sum = 0;
    std::vector<std::pair<long, double>> w;
    for (const Dominance& d : dom) {
      const double x = (t - d.centre) / d.width;
      if (x * x > 30) continue;
      const double v = std::exp(-x * x);
      sum += v;
      w.emplace_back(d.target, v);
    }
    for (const auto& [c, v] : w) {
      if (c >= 0 && sum > 1e-12) row[c] += float(v / sum);
    }
    double blink = 0;
    for (double b : blinks) blink = std::max(blink, blink_at(t - b));
    if (blink_l >= 0) row[blink_l] = std::max(row[blink_l], float(blink));
    if (blink_r >= 0) row[blink_r] = std::max(row[blink_r], float(blink));
    // Gaze: the last move, eased in over 150 ms from the one before.
    size_t g = 0;
    while (g + 1 < gaze.size() && gaze[g + 1].start <= t) ++g;
    const double e = g == 0 ? 1.0 : smoothstep((t - gaze[g].start) / 0.15);
    const double yaw = g == 0 ? gaze[0].yaw : gaze[g - 1].yaw + e * (gaze[g].yaw - gaze[g - 1].yaw);
    const double pitch = g == 0 ? gaze[0].pitch : gaze[g - 1].pitch + e * (gaze[g].pitch - gaze[g - 1].pitch);
    auto set = [&](long c, double v) {
      if (c >= 0) row[c] = float(std::max(0.0, v));
    };
    set(out_l, yaw);
    set(in_r, yaw);
    set(in_l, -yaw);
    set(out_r, -yaw);
    set(up_l, pitch);
    set(up_r, pitch);
    set(down_l, -pitch);
    set(down_r, -pitch);
  }
  return a;
}

std::string wav_bytes(const std::vector<int16_t>& samples, int rate) {
  std::string out;
  auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(char((v >> (8 * i)) & 0xff));
  };
  auto u16 = [&](uint16_t v) {
    out.push_back(char(v & 0xff));
    out.push_back(char(v >> 8));
  };
  const uint32_t data = uint32_t(samples.size() * 2);
  out.reserve(44 + data);
  out += "RIFF";
  u32(36 + data);
  out += "WAVEfmt ";
  u32(16);
  u16(1);  // PCM
  u16(1);  // mono
  u32(uint32_t(rate));
  u32(uint32_t(rate) * 2);
  u16(2);
  u16(16);
  out += "data";
  u32(data);
  for (int16_t s : samples) u16(uint16_t(s));
  return out;
}

}  // namespace pdeface
