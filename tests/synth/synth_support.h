#pragma once
// Fixtures for the synth tests (and bench): generated textures and real-texture crops.
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "io/image.h"
#include "support/cl_support.h"

namespace retex::test {

// A structured RGB texture in [0,1] without repeated patches: blurred colour noise
// (blobs of a few pixels) plus diagonal stripes, deterministic per seed.
inline cv::Mat generatedTexture(cv::Size size, std::uint64_t seed) {
  cv::Mat noise = randomImage(size, 3, seed);
  cv::Mat blobs;
  cv::GaussianBlur(noise, blobs, {0, 0}, 1.5, 1.5, cv::BORDER_REFLECT101);
  cv::Mat out(size, CV_32FC3);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const float stripe = 0.5f + 0.5f * std::sin(0.45f * float(x) + 0.2f * float(y));
      const cv::Vec3f b = blobs.at<cv::Vec3f>(y, x), n = noise.at<cv::Vec3f>(y, x);
      cv::Vec3f v;
      for (int c = 0; c < 3; ++c) v[c] = std::clamp(0.5f + 3.0f * (b[c] - 0.5f) * 0.6f + 0.25f * stripe + 0.05f * n[c] - 0.12f, 0.0f, 1.0f);
      out.at<cv::Vec3f>(y, x) = v;
    }
  return out;
}

// The real textures in <data>/textures, each scaled (area) so its shorter side is
// `short_side` pixels.
inline std::vector<std::pair<std::string, cv::Mat>> realTextures(const std::filesystem::path& data, int short_side) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(data / "textures"))
    if (e.path().extension() == ".png" || e.path().extension() == ".jpg") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<std::pair<std::string, cv::Mat>> out;
  for (const auto& f : files) {
    io::ImageReadOptions ro;
    ro.channels = 3;
    cv::Mat img = io::readImage(f, ro);
    const double s = double(short_side) / std::min(img.cols, img.rows);
    cv::Mat scaled;
    cv::resize(img, scaled, {}, s, s, cv::INTER_AREA);
    out.emplace_back(f.filename().string(), scaled);
  }
  return out;
}

}  // namespace retex::test
