#include "server/speech.h"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/request/wire_values.h"

extern char** environ;

namespace pdeface::server {

namespace {

using json = nlohmann::json;

// Valid UTF-8 without C0 controls (but \t and \n) or DEL; `bad` gets the first offender.
bool clean_text(std::string_view s, std::string* why) {
  for (size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      if ((c < 0x20 && c != '\t' && c != '\n') || c == 0x7f) {
        *why = "a control character (byte " + std::to_string(i) + ")";
        return false;
      }
      ++i;
      continue;
    }
    const int n = c >= 0xf0 && c < 0xf5 ? 4 : c >= 0xe0 ? 3 : c >= 0xc2 && c < 0xe0 ? 2 : 0;
    if (n == 0 || i + size_t(n) > s.size()) {
      *why = "not UTF-8 (byte " + std::to_string(i) + ")";
      return false;
    }
    for (int k = 1; k < n; ++k) {
      if ((static_cast<unsigned char>(s[i + size_t(k)]) & 0xc0) != 0x80) {
        *why = "not UTF-8 (byte " + std::to_string(i) + ")";
        return false;
      }
    }
    i += size_t(n);
  }
  return true;
}

// The byte offset of 1-based character `pos` of UTF-8 `s` (s.size() past its end).
size_t char_offset(std::string_view s, int pos) {
  size_t i = 0;
  for (int c = 1; c < pos && i < s.size(); ++c) {
    ++i;
    while (i < s.size() && (static_cast<unsigned char>(s[i]) & 0xc0) == 0x80) ++i;
  }
  return i;
}

// Writes all of `data` to fd, then reads fd_out to its end (at most `cap` bytes) before the deadline.
Status exchange(int fd_in, int fd_out, std::string_view data, size_t cap, std::chrono::steady_clock::time_point deadline,
                std::string* out) {
  // A helper that exits before reading makes write raise SIGPIPE: blocked on this thread and
  // taken back if pending, so it never reaches the server's default action.
  sigset_t pipe_set, old_set;
  sigemptyset(&pipe_set);
  sigaddset(&pipe_set, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_set, &old_set);
  size_t written = 0;
  while (written < data.size()) {
    const ssize_t n = ::write(fd_in, data.data() + written, data.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the helper exited early: its status says why
    written += size_t(n);
  }
  ::close(fd_in);
  const timespec zero{0, 0};
  while (sigtimedwait(&pipe_set, nullptr, &zero) == SIGPIPE) {
  }
  pthread_sigmask(SIG_SETMASK, &old_set, nullptr);
  char buf[65536];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return internal_error("speech synthesis timed out");
    pollfd p{fd_out, POLLIN, 0};
    const int r = ::poll(&p, 1, int(std::min<long long>(left.count(), INT_MAX)));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    const ssize_t n = ::read(fd_out, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Status::ok();
    out->append(buf, size_t(n));
    if (out->size() > cap) return internal_error("speech output too large");
  }
}

Expected<Speech> parse_helper_output(const std::string& out, const std::string& text) {
  Speech s;
  std::istringstream in(out);
  std::string line;
  if (!std::getline(in, line) || line != "pdeface-espeak 1") return internal_error("unexpected speech helper output");
  struct RawWord {
    int ms, pos, len;
  };
  std::vector<RawWord> words;
  size_t samples = 0;
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::string tag;
    l >> tag;
    if (tag == "rate") {
      l >> s.sample_rate;
    } else if (tag == "W") {
      RawWord w{};
      l >> w.ms >> w.pos >> w.len;
      words.push_back(w);
    } else if (tag == "P") {
      int ms = 0;
      std::string name;
      l >> ms >> name;
      s.track.phonemes.push_back({ms / 1000.0, name});
    } else if (tag == "samples") {
      l >> samples;
      break;
    }
  }
  const size_t at = size_t(in.tellg());
  if (s.sample_rate <= 0 || at + 2 * samples != out.size()) return internal_error("truncated speech helper output");
  s.samples.resize(samples);
  std::memcpy(s.samples.data(), out.data() + at, 2 * samples);  // little-endian int16, as the helper writes
  s.track.duration_s = double(samples) / double(s.sample_rate);
  for (size_t i = 0; i < words.size(); ++i) {
    const double start = words[i].ms / 1000.0;
    double end = i + 1 < words.size() ? words[i + 1].ms / 1000.0 : s.track.duration_s;
    // A word ends at the first pause after it starts.
    for (const SpeechPhoneme& p : s.track.phonemes) {
      if (p.start_s > start && p.start_s < end && !p.name.empty() && p.name[0] == '_') end = p.start_s;
    }
    const size_t b = char_offset(text, words[i].pos), e = char_offset(text, words[i].pos + words[i].len);
    s.track.words.push_back({start, std::max(0.0, end - start), text.substr(b, e - b)});
  }
  return s;
}

}  // namespace

Expected<SpeechRequest> parse_speech_json(std::string_view body) {
  const json j = json::parse(body.begin(), body.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return invalid_argument("the body is not valid JSON", "body");
  if (!j.is_object()) return invalid_argument("the body must be a JSON object", "body");
  SpeechRequest r;
  bool has_text = false;
  for (const auto& item : j.items()) {
    const std::string& key = item.key();
    const json& v = item.value();
    if (key == "text" || key == "voice" || key == "model" || key == "profile") {
      if (!v.is_string()) return invalid_argument("must be a string", key);
      const std::string s = v.get<std::string>();
      if (key == "text") {
        if (s.size() > kMaxSpeechTextBytes) {
          return out_of_range("at most " + std::to_string(kMaxSpeechTextBytes) + " bytes of text (" +
                                  std::to_string(s.size()) + " given)",
                              "text");
        }
        std::string why;
        if (!clean_text(s, &why)) return invalid_argument("the text has " + why, "text");
        if (s.find_first_not_of(" \t\n") == std::string::npos) return invalid_argument("nothing to say", "text");
        r.text = s;
        has_text = true;
      } else if (key == "voice") {
        if (s.empty() || s.size() > 40 || s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_+-") != std::string::npos) {
          return invalid_argument("not a voice name ('" + clip_name(s) + "'; eSpeak NG's, e.g. en-us)", "voice");
        }
        r.voice = s;
      } else if (key == "model") {
        if (s.size() > 64) return invalid_argument("model id longer than 64 bytes", "model");
        r.model = s;
      } else {
        PDEFACE_ASSIGN_OR_RETURN(r.profile, parse_avatar_profile(s, "profile"));
      }
    } else if (key == "rate") {
      if (!v.is_number()) return invalid_argument("must be a number (words a minute)", "rate");
      const double rate = v.get<double>();
      if (!(rate >= 80 && rate <= 450)) return out_of_range("must be within 80..450 words a minute", "rate");
      r.rate = int(rate);
    } else {
      // An empty key names the body: an error always names a field.
      return invalid_argument("unknown key '" + clip_name(key) + "' (expected text, voice, rate, model, profile)",
                              key.empty() ? "body" : clip_name(key));
    }
  }
  if (!has_text) return invalid_argument("required", "text");
  return r;
}

std::string speech_helper_path() {
  if (const char* env = std::getenv("PDEFACE_ESPEAK"); env && *env) return env;
  char self[4096];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return "pdeface-espeak";
  std::string dir(self, size_t(n));
  dir = dir.substr(0, dir.rfind('/') + 1);
  return dir + "pdeface-espeak";
}

Expected<Speech> synthesize_speech(const SpeechRequest& request, const std::string& helper,
                                   std::chrono::milliseconds timeout) {
  if (::access(helper.c_str(), X_OK) != 0) return internal_error("speech is not available: no " + helper);
  int to_child[2], from_child[2];
  if (::pipe2(to_child, O_CLOEXEC) != 0) return internal_error("pipe failed");
  if (::pipe2(from_child, O_CLOEXEC) != 0) {
    ::close(to_child[0]);
    ::close(to_child[1]);
    return internal_error("pipe failed");
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, to_child[0], 0);
  posix_spawn_file_actions_adddup2(&actions, from_child[1], 1);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  const std::string rate = std::to_string(request.rate);
  std::vector<char*> argv = {const_cast<char*>(helper.c_str()), const_cast<char*>(request.voice.c_str()),
                             const_cast<char*>(rate.c_str()), nullptr};
  pid_t pid = -1;
  const int spawned = posix_spawn(&pid, helper.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(to_child[0]);
  ::close(from_child[1]);
  if (spawned != 0) {
    ::close(to_child[1]);
    ::close(from_child[0]);
    return internal_error("could not start " + helper);
  }
  std::string out;
  const size_t cap = size_t(61) * 48000 * 2 + (size_t(1) << 20);
  const Status io = exchange(to_child[1], from_child[0], request.text, cap, std::chrono::steady_clock::now() + timeout, &out);
  ::close(from_child[0]);
  if (!io.is_ok()) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!io.is_ok()) return io;
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 3) return not_found("eSpeak NG has no voice '" + request.voice + "' (espeak-ng --voices lists them)", "voice");
  if (code == 5) return out_of_range("the speech would be longer than 60 s; shorten the text or speak faster", "text");
  if (code != 0) return internal_error("speech synthesis failed (status " + std::to_string(code) + ")");
  return parse_helper_output(out, request.text);
}

}  // namespace pdeface::server
