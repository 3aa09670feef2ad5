#include "io/corrections_json.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "io/json_fields.h"

namespace retex::io {

namespace {

using nlohmann::json;

}  // namespace

std::vector<TrajectoryCorrection> parseCorrections(std::string_view bytes, const std::string& subject,
                                                   const CorrectionLimits& limits) {
  json j;
  try {
    j = json::parse(bytes.begin(), bytes.end());
  } catch (const json::exception& e) {
    throw InvalidInput(fmt::format("corrections file is not valid JSON: {}", e.what()), subject);
  }
  RETEX_CHECK_INPUT(j.is_object(), subject, "corrections file must be a JSON object with a \"corrections\" array");
  RETEX_CHECK_INPUT(j.contains("corrections"), subject, "corrections file has no \"corrections\" key");
  const json& arr = j.at("corrections");
  RETEX_CHECK_INPUT(arr.is_array(), subject, "\"corrections\" must be an array, got {}", arr.type_name());
  std::vector<TrajectoryCorrection> out;
  out.reserve(arr.size());
  std::set<std::pair<int, int>> seen;
  for (std::size_t k = 0; k < arr.size(); ++k) {
    const json& e = arr[k];
    const std::string at = fmt::format("corrections[{}]", k);
    RETEX_CHECK_INPUT(e.is_object(), subject, "{} must be an object {{\"frame\", \"point\", \"x\", \"y\"}}", at);
    for (const char* key : {"frame", "point", "x", "y"})
      RETEX_CHECK_INPUT(e.contains(key), subject, "{} has no \"{}\"", at, key);
    TrajectoryCorrection c;
    c.frame = detail::jsonIndex(e.at("frame"), at + ".frame", subject);
    c.point = detail::jsonIndex(e.at("point"), at + ".point", subject);
    RETEX_CHECK_INPUT(limits.frames < 0 || c.frame < limits.frames, subject,
                      "{}.frame {} is out of range: the clip has {} frames", at, c.frame, limits.frames);
    RETEX_CHECK_INPUT(limits.points < 0 || c.point < limits.points, subject,
                      "{}.point {} is out of range: the mesh has {} points", at, c.point, limits.points);
    c.pos = {detail::jsonCoordinate(e.at("x"), at + ".x", subject), detail::jsonCoordinate(e.at("y"), at + ".y", subject)};
    RETEX_CHECK_INPUT(seen.insert({c.frame, c.point}).second, subject,
                      "{} corrects point {} in frame {} a second time", at, c.point, c.frame);
    out.push_back(c);
  }
  return out;
}

std::vector<TrajectoryCorrection> readCorrections(const std::filesystem::path& path, const CorrectionLimits& limits) {
  return parseCorrections(readFile(path), path.string(), limits);
}

}  // namespace retex::io
