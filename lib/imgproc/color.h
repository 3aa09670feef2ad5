#pragma once
// Colour conversions on 3- or 4-channel float images (alpha passes through).
// RGB is sRGB-encoded in [0, 1] (set linear_rgb for linear input/output).
//   CIELab: D65, L in [0, 100], a/b about [-128, 127] — as cv::COLOR_RGB2Lab on float.
//   YCbCr: BT.601 full range (JPEG), Y/Cb/Cr in [0, 1], Cb/Cr centred at 0.5, order Y, Cb, Cr.
#include <cmath>

#include "cl/device_image.h"

namespace retex {

// The sRGB transfer curve (IEC 61966-2-1) on one value: encoded -> linear light and back.
inline float srgbDecode(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }
inline float srgbEncode(float c) { return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f; }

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
