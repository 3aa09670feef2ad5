#include "io/points_json.h"

#include <cmath>
#include <limits>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "io/json_fields.h"

namespace retex::io {

namespace {

using nlohmann::json;

json parseJson(std::string_view bytes, const std::string& subject, const char* what) {
  try {
    return json::parse(bytes.begin(), bytes.end());
  } catch (const json::exception& e) {
    throw InvalidInput(fmt::format("{} is not valid JSON: {}", what, e.what()), subject);
  }
}

}  // namespace

PointSet parsePoints(std::string_view bytes, const std::string& subject) {
  const json j = parseJson(bytes, subject, "points file");
  RETEX_CHECK_INPUT(j.is_object(), subject, "points file must be a JSON object with a \"points\" array");
  RETEX_CHECK_INPUT(j.contains("points"), subject, "points file has no \"points\" key");
  const json& arr = j.at("points");
  RETEX_CHECK_INPUT(arr.is_array(), subject, "\"points\" must be an array, got {}", arr.type_name());
  RETEX_CHECK_INPUT(!arr.empty(), subject, "\"points\" is empty");
  PointSet set;
  set.ids.reserve(arr.size());
  set.points.reserve(arr.size());
  const bool objects = arr[0].is_object();
  std::set<int> seen;
  for (size_t i = 0; i < arr.size(); ++i) {
    const json& e = arr[i];
    const std::string at = fmt::format("points[{}]", i);
    int id = static_cast<int>(std::min<size_t>(i, std::numeric_limits<int>::max()));
    cv::Point2f p;
    if (objects) {
      RETEX_CHECK_INPUT(e.is_object(), subject, "{} must be an object {{\"x\": .., \"y\": ..}} like points[0]", at);
      RETEX_CHECK_INPUT(e.contains("x") && e.contains("y"), subject, "{} needs \"x\" and \"y\"", at);
      p.x = detail::jsonCoordinate(e.at("x"), at + ".x", subject);
      p.y = detail::jsonCoordinate(e.at("y"), at + ".y", subject);
      if (e.contains("id")) id = detail::jsonIndex(e.at("id"), at + ".id", subject);
    } else {
      RETEX_CHECK_INPUT(e.is_array() && e.size() == 2, subject, "{} must be an array [x, y] like points[0]", at);
      p.x = detail::jsonCoordinate(e[0], at + "[0]", subject);
      p.y = detail::jsonCoordinate(e[1], at + "[1]", subject);
    }
    RETEX_CHECK_INPUT(seen.insert(id).second, subject, "duplicate point id {} at {}", id, at);
    set.ids.push_back(id);
    set.points.push_back(p);
  }
  return set;
}

PointSet readPoints(const std::filesystem::path& path) { return parsePoints(readFile(path), path.string()); }

std::string tracksToJson(const Tracks& t) {
  RETEX_CHECK(t.frames >= 0 && static_cast<size_t>(t.frames) == t.samples.size(),
              "tracks: {} frames but {} sample rows", t.frames, t.samples.size());
  RETEX_CHECK(t.frames == 0 || (t.key_frame >= 0 && t.key_frame < t.frames), "tracks: key frame {} out of [0, {})",
              t.key_frame, t.frames);
  for (const auto& row : t.samples)
    RETEX_CHECK(row.size() == t.ids.size(), "tracks: a frame has {} samples for {} points", row.size(), t.ids.size());
  // Written by hand: one point per line, coordinates with 3 decimals (1/1000 px), confidence 4.
  std::string out;
  out += fmt::format("{{\"format\": \"retex-tracks\", \"version\": 1, \"key_frame\": {}, \"frames\": {}, \"points\": [",
                     t.key_frame, t.frames);
  for (size_t p = 0; p < t.ids.size(); ++p) {
    out += p ? ",\n" : "\n";
    out += fmt::format(" {{\"id\": {}, \"track\": [", t.ids[p]);
    for (int f = 0; f < t.frames; ++f) {
      if (f) out += ", ";
      const TrackSample& s = t.samples[f][p];
      if (s.valid && std::isfinite(s.pos.x) && std::isfinite(s.pos.y) && std::isfinite(s.confidence))
        out += fmt::format("[{:.3f}, {:.3f}, {:.4f}]", s.pos.x, s.pos.y, s.confidence);
      else
        out += "null";
    }
    out += "]}";
  }
  out += "\n]}\n";
  return out;
}

Tracks parseTracks(std::string_view bytes, const std::string& subject) {
  const json j = parseJson(bytes, subject, "tracks file");
  RETEX_CHECK_INPUT(j.is_object(), subject, "tracks file must be a JSON object");
  for (const char* k : {"key_frame", "frames", "points"})
    RETEX_CHECK_INPUT(j.contains(k), subject, "tracks file has no \"{}\" key", k);
  Tracks t;
  t.key_frame = detail::jsonIndex(j.at("key_frame"), "key_frame", subject);
  t.frames = detail::jsonIndex(j.at("frames"), "frames", subject);
  RETEX_CHECK_INPUT(t.frames <= (1 << 24), subject, "frames {} is too many", t.frames);
  RETEX_CHECK_INPUT(t.frames == 0 || t.key_frame < t.frames, subject, "key_frame {} out of [0, {})", t.key_frame,
                    t.frames);
  const json& pts = j.at("points");
  RETEX_CHECK_INPUT(pts.is_array(), subject, "\"points\" must be an array");
  RETEX_CHECK_INPUT(pts.size() * static_cast<size_t>(t.frames) <= (size_t(1) << 26), subject,
                    "{} points x {} frames is too many", pts.size(), t.frames);
  t.samples.assign(t.frames, std::vector<TrackSample>(pts.size()));
  std::set<int> seen;
  for (size_t p = 0; p < pts.size(); ++p) {
    const std::string at = fmt::format("points[{}]", p);
    const json& e = pts[p];
    RETEX_CHECK_INPUT(e.is_object() && e.contains("id") && e.contains("track"), subject,
                      "{} must be an object with \"id\" and \"track\"", at);
    const int id = detail::jsonIndex(e.at("id"), at + ".id", subject);
    RETEX_CHECK_INPUT(seen.insert(id).second, subject, "duplicate point id {} at {}", id, at);
    t.ids.push_back(id);
    const json& tr = e.at("track");
    RETEX_CHECK_INPUT(tr.is_array() && tr.size() == static_cast<size_t>(t.frames), subject,
                      "{}.track must be an array of {} entries", at, t.frames);
    for (int f = 0; f < t.frames; ++f) {
      const json& s = tr[f];
      if (s.is_null()) continue;
      const std::string sat = fmt::format("{}.track[{}]", at, f);
      RETEX_CHECK_INPUT(s.is_array() && s.size() == 3, subject, "{} must be null or [x, y, confidence]", sat);
      TrackSample& out = t.samples[f][p];
      out.pos = {detail::jsonCoordinate(s[0], sat + "[0]", subject), detail::jsonCoordinate(s[1], sat + "[1]", subject)};
      out.confidence = detail::jsonCoordinate(s[2], sat + "[2]", subject);
      RETEX_CHECK_INPUT(out.confidence >= 0.0f && out.confidence <= 1.0f, subject, "{} confidence must be in [0, 1]",
                        sat);
      out.valid = true;
    }
  }
  return t;
}

void writeTracks(const std::filesystem::path& path, const Tracks& tracks) {
  writeFileAtomic(path, tracksToJson(tracks));
}

}  // namespace retex::io
