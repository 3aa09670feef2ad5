#include "imgproc/resample.h"

#include <string>

namespace retex {

void RemapOptions::check() const {
  int b = static_cast<int>(border);
  RETEX_CHECK_ARG(b >= 0 && b <= 2, "border", "unknown border mode {}", b);
}

cl::DeviceImage remapBilinear(const cl::DeviceImage& src, const cl::DeviceImage& map, const RemapOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(map.channels() == 2, "map", "a coordinate map has 2 channels (x, y), got {}", map.channels());
  cl::Context& ctx = src.context();
  cl::DeviceImage dst(ctx, map.width(), map.height(), src.channels());
  auto k = ctx.kernel("imgproc/resample", "remap_bilinear",
                      {{"CH", std::to_string(src.channels())},
                       {"BORDER", std::to_string(static_cast<int>(options.border))}});
  const cv::Scalar& b = options.border_value;
  cl_float4 border = {{float(b[0]), float(b[1]), float(b[2]), float(b[3])}};
  ctx.run(k, {size_t(map.width()), size_t(map.height())}, src, src.width(), src.height(), map, dst, map.width(),
          map.height(), border);
  return dst;
}

}  // namespace retex
