#include "imgproc/color.h"

#include <string>

namespace retex {

const char* colorKernelName(ColorConversion conversion) {
  switch (conversion) {
    case ColorConversion::RgbToLab: return "rgb_to_lab";
    case ColorConversion::LabToRgb: return "lab_to_rgb";
    case ColorConversion::RgbToYCbCr: return "rgb_to_ycbcr";
    case ColorConversion::YCbCrToRgb: return "ycbcr_to_rgb";
  }
  throw Error("unknown colour conversion");
}

cl::DeviceImage convertColor(const cl::DeviceImage& src, ColorConversion conversion, const ColorOptions& options) {
  options.check();
  RETEX_CHECK_INPUT(src.channels() == 3 || src.channels() == 4, "image",
                    "colour conversion needs 3 or 4 channels, got {}", src.channels());
  cl::Context& ctx = src.context();
  cl::Defines defs{{"CH", std::to_string(src.channels())}};
  if (options.linear_rgb) defs["LINEAR_RGB"] = "";
  cl::DeviceImage dst(ctx, src.width(), src.height(), src.channels());
  auto k = ctx.kernel("imgproc/color", colorKernelName(conversion), defs);
  ctx.run(k, {size_t(src.width()), size_t(src.height())}, src, dst, src.width(), src.height());
  return dst;
}

}  // namespace retex
