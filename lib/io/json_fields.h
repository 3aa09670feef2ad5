#pragma once
// Internal helpers of lib/io's JSON readers (points.json, tracks.json, corrections.json): one
// checked field each, InvalidInput naming the file and the field (not installed API).
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace retex::io::detail {

// A finite coordinate within +-1e7 (pixels), as a float.
inline float jsonCoordinate(const nlohmann::json& v, const std::string& what, const std::string& subject) {
  RETEX_CHECK_INPUT(v.is_number(), subject, "{} must be a number, got {}", what, v.type_name());
  const double d = v.get<double>();
  RETEX_CHECK_INPUT(std::isfinite(d) && std::fabs(d) <= 1.0e7, subject, "{} must be a finite number within +-1e7, got {}",
                    what, d);
  return static_cast<float>(d);
}

// A non-negative integer that fits an int (an id, a frame or point index, a count).
inline int jsonIndex(const nlohmann::json& v, const std::string& what, const std::string& subject) {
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

}  // namespace retex::io::detail
