#pragma once
// Colour conversions on 3- or 4-channel float images (alpha passes through).
// RGB is sRGB-encoded in [0, 1] (set linear_rgb for linear input/output).
//   CIELab: D65, L in [0, 100], a/b about [-128, 127] — as cv::COLOR_RGB2Lab on float.
//   YCbCr: BT.601 full range (JPEG), Y/Cb/Cr in [0, 1], Cb/Cr centred at 0.5, order Y, Cb, Cr.
#include "cl/device_image.h"

namespace retex {

enum class ColorConversion { RgbToLab, LabToRgb, RgbToYCbCr, YCbCrToRgb };

struct ColorOptions {
  bool linear_rgb = false;  // Lab only: RGB values are linear (no sRGB transfer curve)
  void check() const {}
};

// Kernel name of a conversion ("rgb_to_lab", ...).
const char* colorKernelName(ColorConversion conversion);

cl::DeviceImage convertColor(const cl::DeviceImage& src, ColorConversion conversion, const ColorOptions& options = {});

namespace ref {
cv::Mat convertColor(const cv::Mat& src, ColorConversion conversion, const ColorOptions& options = {});
}  // namespace ref

}  // namespace retex
