#pragma once
// Angle helpers shared by the stages.
#include <cmath>

namespace retex {

// `deg` wrapped into (-period/2, period/2] (period 360: (-180, 180]; 180 for undirected
// orientations, 90 for square symmetry).
inline double wrapDegrees(double deg, double period = 360.0) {
  double a = std::fmod(deg, period);
  if (a <= -period / 2) a += period;
  if (a > period / 2) a -= period;
  return a;
}

}  // namespace retex
