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

namespace retex::io {

namespace {

using nlohmann::json;

// A non-negative integer that fits an int (frame or point index).
int index(const json& v, const std::string& what, const std::string& subject) {
  RETEX_CHECK_INPUT(v.is_number_integer(), subject, "{} must be an integer, got {}", what,
                    v.is_number() ? std::string("a non-integer number") : std::string(v.type_name()));
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    RETEX_CHECK_INPUT(u <= static_cast<std::uint64_t>(std::numeric_limits<int>::max()), subject,
                      "{} must be in [0, {}], got {}", what, std::numeric_limits<int>::max(), u);
    return static_cast<int>(u);
  }
  const auto i = v.get<std::int64_t>();
  RETEX_CHECK_INPUT(i >= 0 && i <= std::numeric_limits<int>::max(), subject, "{} must be in [0, {}], got {}", what,
                    std::numeric_limits<int>::max(), i);
  return static_cast<int>(i);
}

// A finite coordinate within +-1e7 pixels.
float coordinate(const json& v, const std::string& what, const std::string& subject) {
  RETEX_CHECK_INPUT(v.is_number(), subject, "{} must be a number, got {}", what, v.type_name());
  const double d = v.get<double>();
  RETEX_CHECK_INPUT(std::isfinite(d) && std::fabs(d) <= 1.0e7, subject,
                    "{} must be a finite number within +-1e7, got {}", what, d);
  return static_cast<float>(d);
}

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
    c.frame = index(e.at("frame"), at + ".frame", subject);
    c.point = index(e.at("point"), at + ".point", subject);
    RETEX_CHECK_INPUT(limits.frames < 0 || c.frame < limits.frames, subject,
                      "{}.frame {} is out of range: the clip has {} frames", at, c.frame, limits.frames);
    RETEX_CHECK_INPUT(limits.points < 0 || c.point < limits.points, subject,
                      "{}.point {} is out of range: the mesh has {} points", at, c.point, limits.points);
    c.pos = {coordinate(e.at("x"), at + ".x", subject), coordinate(e.at("y"), at + ".y", subject)};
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
