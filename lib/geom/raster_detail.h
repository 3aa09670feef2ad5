#pragma once
// Internal to lib/geom/raster*.cpp: the camera as the float32 values the kernel gets,
// so the kernel and its twin start from the same bits.
#include "geom/camera.h"
#include "geom/raster.h"

namespace retex::geom::detail {

struct CameraF {
  float r[3][4];  // rows of [R | t]
  float k[4];     // fx, fy, cx, cy
  float skew;     // K(0,1)
};

inline CameraF cameraF(const Camera& c) {
  CameraF f{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) f.r[i][j] = static_cast<float>(c.R(i, j));
    f.r[i][3] = static_cast<float>(c.t[i]);
  }
  f.k[0] = static_cast<float>(c.K(0, 0));
  f.k[1] = static_cast<float>(c.K(1, 1));
  f.k[2] = static_cast<float>(c.K(0, 2));
  f.k[3] = static_cast<float>(c.K(1, 2));
  f.skew = static_cast<float>(c.K(0, 1));
  return f;
}

// Checks shared by the kernel wrapper and the twin: the image is addressable with int
// pixel indices and float pixel centres stay exact (sides <= 2^22 would do; we take 2^16).
void checkRasterInputs(const Camera& camera, const RasterOptions& options);

// The device offers 64-bit atom_min (cl_khr_int64_base_atomics + extended_atomics).
bool hasInt64Atomics(cl::Context& ctx);

}  // namespace retex::geom::detail
