#include "core/formats/model_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/base/byte_io.h"

namespace pdeface {

namespace {

constexpr char kMagic[4] = {'P', 'D', 'E', 'F'};
constexpr size_t kHeaderBytes = 16;
constexpr size_t kTrailerBytes = 4;
constexpr uint16_t kFlagDeflate = 1;
constexpr int kMinExponent = -80, kMaxExponent = 16;

// Smallest power-of-two step 2^e with max|x| / 2^e <= 32767.
int q16_exponent(const Eigen::MatrixXd& m) {
  const double max_abs = m.size() == 0 ? 0.0 : m.cwiseAbs().maxCoeff();
  if (max_abs == 0) return kMinExponent;
  int e = int(std::ceil(std::log2(max_abs / 32767.0)));
  while (std::ldexp(32767.0, e) < max_abs) ++e;
  while (e > kMinExponent && std::ldexp(32767.0, e - 1) >= max_abs) --e;
  return std::clamp(e, kMinExponent, kMaxExponent);
}

// Matrices: f64 row-major; or q16: exponent, then the int16 values column by column, each
// column delta-coded down the curves (neighbouring curves are alike) and split into a plane of
// low bytes and a plane of high bytes, which is what deflate compresses well.
void put_matrix(ByteWriter& w, const Eigen::MatrixXd& m, CoefficientEncoding enc) {
  if (enc == CoefficientEncoding::kFloat64) {
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      for (Eigen::Index c = 0; c < m.cols(); ++c) w.f64(m(r, c));
    return;
  }
  const int e = q16_exponent(m);
  w.u8(uint8_t(int8_t(e)));
  std::string lo, hi;
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    uint16_t prev = 0;
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      const auto q = uint16_t(int16_t(std::lround(std::ldexp(m(r, c), -e))));
      const auto d = uint16_t(q - prev);
      prev = q;
      lo.push_back(char(d & 0xff));
      hi.push_back(char(d >> 8));
    }
  }
  w.bytes(lo);
  w.bytes(hi);
}

bool get_matrix(ByteReader& rd, Eigen::Index rows, Eigen::Index cols, CoefficientEncoding enc, Eigen::MatrixXd* out) {
  out->resize(rows, cols);
  const size_t count = size_t(rows * cols);
  if (enc == CoefficientEncoding::kFloat64) {
    if (!rd.need(count * 8)) return false;
    for (Eigen::Index r = 0; r < rows; ++r)
      for (Eigen::Index c = 0; c < cols; ++c) (*out)(r, c) = rd.f64();
    return rd.ok();
  }
  const int e = int8_t(rd.u8());
  if (!rd.ok() || e < kMinExponent || e > kMaxExponent) return false;
  const std::string_view lo = rd.take(count), hi = rd.take(count);
  if (!rd.ok()) return false;
  size_t i = 0;
  for (Eigen::Index c = 0; c < cols; ++c) {
    uint16_t prev = 0;
    for (Eigen::Index r = 0; r < rows; ++r, ++i) {
      const auto d = uint16_t(uint8_t(lo[i]) | uint8_t(hi[i]) << 8);
      prev = uint16_t(prev + d);
      (*out)(r, c) = std::ldexp(double(int16_t(prev)), e);
    }
  }
  return true;
}

Status corrupt(const std::string& what) { return data_loss("model file is corrupt: " + what, "model"); }

// The lowest version that holds the model: 4 for the spline form, 3 with a name table, 2 with
// splits, else 1.
uint16_t pdef_version(const FaceModel& m) {
  if (m.form != SurfaceForm::kPatches) return kPdefVersion4;
  if (!m.arkit_names.empty()) return kPdefVersion3;
  return m.splits.empty() ? kPdefVersion1 : kPdefVersion;
}

}  // namespace

Expected<std::string> save_pdef(const FaceModel& model, const PdefWriteOptions& options) {
  PDEFACE_RETURN_IF_ERROR(validate_model(model));
  const int k = model.coefficient_count();
  ByteWriter p;
  p.u8(uint8_t(options.encoding));
  p.u8(uint8_t(model.closure));
  p.u16(uint16_t(model.modes));
  p.u16(uint16_t(model.curve_count()));
  p.u16(uint16_t(model.descriptors.size()));
  p.u8(model.uv.size() != 0 ? 1 : 0);
  p.u8(uint8_t(model.form));
  p.f64(model.smoothing);
  p.str16(model.id);
  p.str16(model.name);
  p.str16(model.units);
  p.str16(model.source);
  p.str16(model.licence);
  const uint16_t version = pdef_version(model);
  if (version >= 2) {
    p.u16(uint16_t(model.splits.size()));
    for (const CurveSplit& sp : model.splits) {
      p.u16(uint16_t(sp.curve));
      p.u8(uint8_t(sp.openings.size()));
      for (const Opening& o : sp.openings) {
        p.str16(o.name);
        p.f64(o.v_begin);
        p.f64(o.v_end);
      }
    }
  }
  put_matrix(p, model.neutral, options.encoding);
  if (model.uv.size() != 0) put_matrix(p, model.uv, options.encoding);
  for (const Descriptor& d : model.descriptors) {
    p.str16(d.name);
    p.u16(uint16_t(d.rows.size()));
    for (int r : d.rows) p.u16(uint16_t(r));
    if (!d.rows.empty()) put_matrix(p, d.delta, options.encoding);
  }
  if (version >= 3) {
    p.u16(uint16_t(model.arkit_names.size()));
    for (const ArkitShape& shape : model.arkit_names) {
      p.str16(shape.name);
      p.u8(uint8_t(shape.terms.size()));
      for (const AuTerm& t : shape.terms) {
        p.str16(t.au);
        p.f64(t.weight);
      }
    }
  }
  (void)k;
  const std::string& raw = p.data();
  std::string stored = raw;
  if (options.deflate) {
    uLongf len = compressBound(uLong(raw.size()));
    stored.resize(len);
    if (compress2(reinterpret_cast<Bytef*>(stored.data()), &len, reinterpret_cast<const Bytef*>(raw.data()),
                  uLong(raw.size()), 9) != Z_OK) {
      return internal_error("zlib compression failed");
    }
    stored.resize(len);
  }
  if (raw.size() > kMaxModelFileBytes) return out_of_range("model is larger than the format's cap", "model");
  ByteWriter out;
  out.bytes(std::string(kMagic, 4));
  out.u16(version);
  out.u16(options.deflate ? kFlagDeflate : 0);
  out.u32(uint32_t(stored.size()));
  out.u32(uint32_t(raw.size()));
  out.bytes(stored);
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(out.data().data()), uInt(out.data().size()));
  out.u32(uint32_t(crc));
  return std::move(out.data());
}

Expected<FaceModel> load_pdef(std::string_view bytes) {
  if (bytes.size() < kHeaderBytes + kTrailerBytes) return corrupt("truncated (shorter than the header)");
  if (bytes.size() > kMaxModelFileBytes) return out_of_range("model file is larger than 64 MiB", "model");
  if (!is_pdef_bytes(bytes)) return corrupt("not a .pdef file (bad magic)");
  ByteReader h(bytes.substr(4, kHeaderBytes - 4));
  const uint16_t version = h.u16();
  const uint16_t flags = h.u16();
  const uint32_t stored_len = uint32_t(h.u16()) | uint32_t(h.u16()) << 16;
  const uint32_t raw_len = uint32_t(h.u16()) | uint32_t(h.u16()) << 16;
  if (version != kPdefVersion1 && version != kPdefVersion && version != kPdefVersion3 && version != kPdefVersion4) {
    return data_loss("unsupported .pdef version " + std::to_string(version) + " (this build reads versions 1 to 4)",
                     "model");
  }
  if ((flags & ~kFlagDeflate) != 0) return corrupt("unknown flags");
  if (size_t(stored_len) != bytes.size() - kHeaderBytes - kTrailerBytes) {
    return corrupt("truncated or padded (payload size " + std::to_string(stored_len) + " does not match the file)");
  }
  if (raw_len > kMaxModelFileBytes) return corrupt("payload size over the cap");
  ByteReader trailer(bytes.substr(bytes.size() - kTrailerBytes));
  const uint32_t want_crc = uint32_t(trailer.u16()) | uint32_t(trailer.u16()) << 16;
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size() - kTrailerBytes));
  if (uint32_t(crc) != want_crc) return corrupt("checksum mismatch");

  std::string inflated;
  std::string_view payload = bytes.substr(kHeaderBytes, stored_len);
  if (flags & kFlagDeflate) {
    inflated.resize(raw_len);
    uLongf len = raw_len;
    if (uncompress(reinterpret_cast<Bytef*>(inflated.data()), &len, reinterpret_cast<const Bytef*>(payload.data()),
                   uLong(payload.size())) != Z_OK ||
        len != raw_len) {
      return corrupt("compressed payload does not inflate to its stated size");
    }
    payload = inflated;
  } else if (raw_len != stored_len) {
    return corrupt("payload sizes disagree");
  }

  ByteReader rd(payload);
  FaceModel m;
  const uint8_t enc_byte = rd.u8();
  const uint8_t closure = rd.u8();
  const uint16_t modes = rd.u16();
  const uint16_t curves = rd.u16();
  const uint16_t descriptor_count = rd.u16();
  const uint8_t has_uv = rd.u8();
  const uint8_t reserved = rd.u8();
  m.smoothing = rd.f64();
  if (!rd.ok()) return corrupt("truncated header fields");
  if (enc_byte > 1) return corrupt("unknown coefficient encoding");
  if (closure > 1) return corrupt("unknown closure");
  if (modes > kMaxModes) return corrupt("modes over the cap");
  if (curves < 4 || curves > kMaxCurves) return corrupt("bad curve count");
  if (descriptor_count > kMaxDescriptors) return corrupt("descriptor count over the cap");
  if (has_uv > 1 || (version < kPdefVersion4 && reserved != 0)) return corrupt("bad header flags");
  if (reserved > uint8_t(SurfaceForm::kSpline)) return corrupt("unknown surface form");
  m.form = SurfaceForm(reserved);
  const auto enc = CoefficientEncoding(enc_byte);
  m.closure = Closure(closure);
  m.modes = modes;
  m.id = rd.str16(kMaxNameBytes);
  m.name = rd.str16(kMaxTextBytes);
  m.units = rd.str16(kMaxNameBytes);
  m.source = rd.str16(kMaxTextBytes);
  m.licence = rd.str16(kMaxTextBytes);
  if (!rd.ok()) return corrupt("truncated or oversized text fields");
  if (version >= 2) {
    const uint16_t split_count = rd.u16();
    if (!rd.ok() || split_count > kMaxSplits) return corrupt("bad split count");
    m.splits.resize(split_count);
    for (CurveSplit& sp : m.splits) {
      sp.curve = rd.u16();
      const uint8_t openings = rd.u8();
      if (!rd.ok() || openings > kMaxOpeningsPerSplit) return corrupt("bad split header");
      sp.openings.resize(openings);
      for (Opening& o : sp.openings) {
        o.name = rd.str16(kMaxNameBytes);
        o.v_begin = rd.f64();
        o.v_end = rd.f64();
      }
      if (!rd.ok()) return corrupt("truncated split");
    }
  }
  if ((curves - 1 - int(m.splits.size())) % 3 != 0 || curves - int(m.splits.size()) < 4) {
    return corrupt("bad curve count");
  }
  const int k = coefficient_count(m.closure, m.modes);
  if (!get_matrix(rd, curves, 3 * k, enc, &m.neutral)) return corrupt("truncated neutral coefficients");
  if (has_uv && !get_matrix(rd, curves, 2 * k, enc, &m.uv)) return corrupt("truncated uv coefficients");
  m.descriptors.resize(descriptor_count);
  for (Descriptor& d : m.descriptors) {
    d.name = rd.str16(kMaxNameBytes);
    const uint16_t rows = rd.u16();
    if (!rd.ok() || rows > curves) return corrupt("bad descriptor header");
    d.rows.resize(rows);
    for (int& r : d.rows) r = rd.u16();
    if (rows > 0) {
      if (!get_matrix(rd, rows, 3 * k, enc, &d.delta)) return corrupt("truncated descriptor " + d.name);
    } else {
      d.delta.resize(0, 3 * k);
    }
    if (!rd.ok()) return corrupt("truncated descriptor");
  }
  if (version >= 3) {
    // The name table: every count is checked before it sizes anything; validate_model then
    // checks the names, their order, the descriptors they name and the weights.
    const uint16_t shapes = rd.u16();
    // Version 3 holds a table only when there is one; version 4 always writes the count.
    if (!rd.ok() || (shapes == 0 && version < kPdefVersion4) || shapes > kMaxNamedShapes) {
      return corrupt("bad name table size");
    }
    m.arkit_names.resize(shapes);
    for (ArkitShape& shape : m.arkit_names) {
      shape.name = rd.str16(kMaxNameBytes);
      const uint8_t terms = rd.u8();
      if (!rd.ok() || terms == 0 || terms > kMaxNameTerms) return corrupt("bad name table entry");
      shape.terms.resize(terms);
      for (AuTerm& t : shape.terms) {
        t.au = rd.str16(kMaxNameBytes);
        t.weight = rd.f64();
      }
      if (!rd.ok()) return corrupt("truncated name table");
    }
  }
  if (rd.remaining() != 0) return corrupt("trailing bytes after the last descriptor");
  const Status valid = validate_model(m);
  if (!valid.is_ok()) return data_loss("model file is invalid: " + valid.to_string(), "model");
  return m;
}

namespace {

using json = nlohmann::json;

json matrix_json(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

bool matrix_from_json(const json& j, Eigen::Index rows, Eigen::Index cols, Eigen::MatrixXd* out) {
  if (!j.is_array() || Eigen::Index(j.size()) != rows) return false;
  out->resize(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const json& row = j[size_t(r)];
    if (!row.is_array() || Eigen::Index(row.size()) != cols) return false;
    for (Eigen::Index c = 0; c < cols; ++c) {
      if (!row[size_t(c)].is_number()) return false;
      (*out)(r, c) = row[size_t(c)].get<double>();
    }
  }
  return true;
}

}  // namespace

Expected<std::string> save_model_json(const FaceModel& m) {
  PDEFACE_RETURN_IF_ERROR(validate_model(m));
  nlohmann::ordered_json j;
  j["format"] = "pdeface-model";
  j["version"] = pdef_version(m);
  j["id"] = m.id;
  j["name"] = m.name;
  j["units"] = m.units;
  j["source"] = m.source;
  j["licence"] = m.licence;
  j["modes"] = m.modes;
  j["closure"] = closure_name(m.closure);
  j["smoothing"] = m.smoothing;
  if (m.form != SurfaceForm::kPatches) j["surface_form"] = surface_form_name(m.form);
  if (!m.splits.empty()) {
    j["splits"] = nlohmann::ordered_json::array();
    for (const CurveSplit& sp : m.splits) {
      nlohmann::ordered_json openings = nlohmann::ordered_json::array();
      for (const Opening& o : sp.openings) openings.push_back({{"name", o.name}, {"v_begin", o.v_begin}, {"v_end", o.v_end}});
      j["splits"].push_back({{"curve", sp.curve}, {"openings", std::move(openings)}});
    }
  }
  j["neutral"] = matrix_json(m.neutral);
  if (m.uv.size() != 0) j["uv"] = matrix_json(m.uv);
  j["descriptors"] = nlohmann::ordered_json::array();
  for (const Descriptor& d : m.descriptors) {
    j["descriptors"].push_back({{"name", d.name}, {"rows", d.rows}, {"delta", matrix_json(d.delta)}});
  }
  if (!m.arkit_names.empty()) {
    nlohmann::ordered_json names = nlohmann::ordered_json::object();
    for (const ArkitShape& shape : m.arkit_names) {
      nlohmann::ordered_json terms = nlohmann::ordered_json::object();
      for (const AuTerm& t : shape.terms) terms[t.au] = t.weight;
      names[shape.name] = std::move(terms);
    }
    j["arkit_names"] = std::move(names);
  }
  return j.dump(1);
}

Expected<std::vector<ArkitShape>> parse_name_table(const json& j, const std::string& field) {
  if (!j.is_object() || j.empty() || j.size() > kMaxNamedShapes) {
    return invalid_argument("must be an object of 1.." + std::to_string(kMaxNamedShapes) +
                                " ARKit or ICT shapes -> {descriptor: weight}",
                            field);
  }
  std::vector<ArkitShape> out;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string sf = field + "." + it.key().substr(0, 64);
    const ArkitShape* known = find_arkit_shape(it.key());
    if (!known || is_tracker_channel(known->name)) return invalid_argument("not an ARKit-52 or ICT shape name", sf);
    const json& terms = it.value();
    if (!terms.is_object() || terms.empty() || terms.size() > kMaxNameTerms) {
      return invalid_argument("must be an object of 1.." + std::to_string(kMaxNameTerms) + " descriptor -> weight", sf);
    }
    ArkitShape shape{known->name, {}};
    for (auto t = terms.begin(); t != terms.end(); ++t) {
      const std::string tf = sf + "." + t.key().substr(0, 64);
      if (t.key().empty() || t.key().size() > kMaxNameBytes) return invalid_argument("descriptor name must be 1..64 bytes", tf);
      if (!t.value().is_number()) return invalid_argument("weight must be a number", tf);
      const double w = t.value().get<double>();
      if (!std::isfinite(w) || !(w > 0) || w > 1) return out_of_range("weight must be in (0, 1]", tf);
      shape.terms.push_back({t.key(), w});
    }
    for (const ArkitShape& other : out) {
      if (other.name == shape.name) return invalid_argument("names " + shape.name + " twice", sf);
    }
    out.push_back(std::move(shape));
  }
  std::sort(out.begin(), out.end(), [](const ArkitShape& a, const ArkitShape& b) { return a.name < b.name; });
  return out;
}

Expected<FaceModel> load_model_json(std::string_view text) {
  if (text.size() > kMaxModelFileBytes) return out_of_range("model file is larger than 64 MiB", "model");
  const json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return invalid_argument("model JSON does not parse", "model");
  auto str_field = [&](const char* key, std::string* out, size_t cap) -> Status {
    if (!j.contains(key) || !j[key].is_string()) return invalid_argument("missing or not a string", key);
    *out = j[key].get<std::string>();
    if (out->size() > cap) return out_of_range("too long", key);
    return Status::ok();
  };
  // Checked by type first: json::value() throws when the key holds another type.
  if (!j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != "pdeface-model") {
    return invalid_argument("must be \"pdeface-model\"", "format");
  }
  if (!j.contains("version") || !j["version"].is_number_integer() ||
      (j["version"].get<int64_t>() != kPdefVersion1 && j["version"].get<int64_t>() != kPdefVersion &&
       j["version"].get<int64_t>() != kPdefVersion3 && j["version"].get<int64_t>() != kPdefVersion4)) {
    return invalid_argument("unsupported version (this build reads versions 1 to 4)", "version");
  }
  FaceModel m;
  if (j.contains("surface_form")) {
    if (j["version"].get<int64_t>() < 4) return invalid_argument("surface_form needs version 4", "surface_form");
    const json& f = j["surface_form"];
    if (f.is_string() && f.get<std::string>() == "spline") {
      m.form = SurfaceForm::kSpline;
    } else if (!(f.is_string() && f.get<std::string>() == "patches")) {
      return invalid_argument("must be \"patches\" or \"spline\"", "surface_form");
    }
  }
  if (j.contains("splits")) {
    if (j["version"].get<int64_t>() < 2) return invalid_argument("splits need version 2", "splits");
    const json& sj = j["splits"];
    if (!sj.is_array() || sj.size() > size_t(kMaxSplits)) return invalid_argument("must be an array of at most 16 splits", "splits");
    for (size_t i = 0; i < sj.size(); ++i) {
      const std::string field = "splits[" + std::to_string(i) + "]";
      const json& e = sj[i];
      if (!e.is_object() || !e.contains("curve") || !e["curve"].is_number_integer() || !e.contains("openings") ||
          !e["openings"].is_array() || e["openings"].size() > size_t(kMaxOpeningsPerSplit)) {
        return invalid_argument("needs an integer curve and at most 8 openings", field);
      }
      CurveSplit sp;
      const int64_t curve = e["curve"].get<int64_t>();
      if (curve < 0 || curve > kMaxCurves) return out_of_range("curve out of range", field + ".curve");
      sp.curve = int(curve);
      for (size_t o = 0; o < e["openings"].size(); ++o) {
        const json& oj = e["openings"][o];
        const std::string of = field + ".openings[" + std::to_string(o) + "]";
        if (!oj.is_object() || !oj.contains("name") || !oj["name"].is_string() || !oj.contains("v_begin") ||
            !oj["v_begin"].is_number() || !oj.contains("v_end") || !oj["v_end"].is_number()) {
          return invalid_argument("needs name, v_begin and v_end", of);
        }
        Opening op;
        op.name = oj["name"].get<std::string>();
        if (op.name.size() > kMaxNameBytes) return out_of_range("too long", of + ".name");
        op.v_begin = oj["v_begin"].get<double>();
        op.v_end = oj["v_end"].get<double>();
        sp.openings.push_back(std::move(op));
      }
      m.splits.push_back(std::move(sp));
    }
  }
  PDEFACE_RETURN_IF_ERROR(str_field("id", &m.id, kMaxNameBytes));
  PDEFACE_RETURN_IF_ERROR(str_field("name", &m.name, kMaxTextBytes));
  PDEFACE_RETURN_IF_ERROR(str_field("units", &m.units, kMaxNameBytes));
  PDEFACE_RETURN_IF_ERROR(str_field("source", &m.source, kMaxTextBytes));
  PDEFACE_RETURN_IF_ERROR(str_field("licence", &m.licence, kMaxTextBytes));
  if (!j.contains("modes") || !j["modes"].is_number_integer()) return invalid_argument("must be an integer", "modes");
  const int64_t modes = j["modes"].get<int64_t>();
  if (modes < 0 || modes > kMaxModes) return out_of_range("must be in 0..64", "modes");
  m.modes = int(modes);
  std::string closure;
  PDEFACE_RETURN_IF_ERROR(str_field("closure", &closure, kMaxNameBytes));
  PDEFACE_ASSIGN_OR_RETURN(m.closure, parse_closure(closure));
  if (!j.contains("smoothing") || !j["smoothing"].is_number()) return invalid_argument("must be a number", "smoothing");
  m.smoothing = j["smoothing"].get<double>();
  const Eigen::Index k = coefficient_count(m.closure, m.modes);
  if (!j.contains("neutral") || !j["neutral"].is_array() || j["neutral"].size() > size_t(kMaxCurves)) {
    return invalid_argument("must be an array of at most 301 curves", "neutral");
  }
  const auto curves = Eigen::Index(j["neutral"].size());
  if (!matrix_from_json(j["neutral"], curves, 3 * k, &m.neutral)) {
    return invalid_argument("must be curves x 3K numbers", "neutral");
  }
  if (j.contains("uv") && !matrix_from_json(j["uv"], curves, 2 * k, &m.uv)) {
    return invalid_argument("must be curves x 2K numbers", "uv");
  }
  if (!j.contains("descriptors") || !j["descriptors"].is_array() || j["descriptors"].size() > size_t(kMaxDescriptors)) {
    return invalid_argument("must be an array of at most 1024 descriptors", "descriptors");
  }
  for (size_t i = 0; i < j["descriptors"].size(); ++i) {
    const json& dj = j["descriptors"][i];
    const std::string field = "descriptors[" + std::to_string(i) + "]";
    if (!dj.is_object() || !dj.contains("name") || !dj["name"].is_string() || !dj.contains("rows") ||
        !dj["rows"].is_array() || dj["rows"].size() > size_t(curves)) {
      return invalid_argument("needs name, rows and delta", field);
    }
    Descriptor d;
    d.name = dj["name"].get<std::string>();
    for (const json& r : dj["rows"]) {
      if (!r.is_number_integer()) return invalid_argument("rows must be integers", field);
      const int64_t v = r.get<int64_t>();
      if (v < 0 || v >= curves) return out_of_range("row index out of range", field);
      d.rows.push_back(int(v));
    }
    if (!dj.contains("delta") || !matrix_from_json(dj["delta"], Eigen::Index(d.rows.size()), 3 * k, &d.delta)) {
      return invalid_argument("delta must be rows x 3K numbers", field);
    }
    m.descriptors.push_back(std::move(d));
  }
  if (j.contains("arkit_names")) {
    if (j["version"].get<int64_t>() < 3) return invalid_argument("arkit_names need version 3", "arkit_names");
    PDEFACE_ASSIGN_OR_RETURN(m.arkit_names, parse_name_table(j["arkit_names"], "arkit_names"));
  }
  PDEFACE_RETURN_IF_ERROR(validate_model(m));
  return m;
}

Expected<std::string> read_file(const std::string& path, size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return io_error("cannot open " + path + ": " + std::strerror(errno), path);
  std::string out;
  char buf[65536];
  while (in) {
    in.read(buf, sizeof(buf));
    out.append(buf, size_t(in.gcount()));
    if (out.size() > max_bytes) return out_of_range(path + " is larger than " + std::to_string(max_bytes) + " bytes", path);
  }
  if (in.bad()) return io_error("cannot read " + path, path);
  return out;
}

Status write_file_atomic(const std::string& path, std::string_view bytes) {
  std::string tmp = path + ".tmp.XXXXXX";
  const int fd = mkstemp(tmp.data());
  if (fd < 0) return io_error("cannot create a temporary file beside " + path + ": " + std::strerror(errno), path);
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return io_error("cannot write " + path + ": " + err, path);
    }
    done += size_t(n);
  }
  if (::fchmod(fd, 0644) != 0 || ::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    return io_error("cannot flush " + path, path);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    return io_error("cannot rename onto " + path + ": " + err, path);
  }
  // The rename itself must survive a crash too: flush the directory entry.
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);  // best effort: some file systems refuse fsync on directories
    ::close(dfd);
  }
  return Status::ok();
}

bool is_pdef_bytes(std::string_view bytes) { return bytes.size() >= 4 && std::memcmp(bytes.data(), kMagic, 4) == 0; }

Expected<FaceModel> load_model(std::string_view bytes) {
  return is_pdef_bytes(bytes) ? load_pdef(bytes) : load_model_json(bytes);
}

Expected<FaceModel> load_model_file(const std::string& path) {
  PDEFACE_ASSIGN_OR_RETURN(const std::string bytes, read_file(path));
  Expected<FaceModel> m = load_model(bytes);
  if (!m) return Status(m.status().code(), path + ": " + m.status().message(), m.status().field());
  return m;
}

}  // namespace pdeface
