#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <cstdlib>

#include <jpeglib.h>
#include <png.h>
#include <tiffio.h>

#include "io/codecs.h"
#include "io/image.h"
#include "io_test_util.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::io;
using retex::test::freshTempDir;
using retex::test::readBytes;
using retex::test::writeBytes;

namespace {

// A 7x5 RGB float image with distinct, exactly representable 8-bit values per channel.
cv::Mat gradientRgb(int channels = 3) {
  cv::Mat img(5, 7, CV_32FC(channels));
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      float* p = img.ptr<float>(y) + x * channels;
      p[0] = float(x * 30) / 255.0f;  // R
      p[1] = float(y * 50) / 255.0f;  // G
      if (channels >= 3) p[2] = float(200 - x * 10) / 255.0f;  // B
      if (channels == 4) p[3] = float(100 + x * 20) / 255.0f;  // A
    }
  }
  return img;
}

double maxAbsDiff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

}  // namespace

TEST_CASE("PNG round trip keeps RGB order and 8-bit values", "[io][image]") {
  const auto dir = freshTempDir("io_png_rgb");
  const cv::Mat img = gradientRgb();
  writeImage(dir / "a.png", img);
  // On disk the file is an ordinary BGR PNG: pixel (0,6) has R=180, G=0, B=140.
  const cv::Mat raw = cv::imread((dir / "a.png").string(), cv::IMREAD_UNCHANGED);
  REQUIRE(raw.type() == CV_8UC3);
  CHECK(raw.at<cv::Vec3b>(0, 6) == cv::Vec3b(140, 0, 180));
  const cv::Mat back = readImage(dir / "a.png");
  REQUIRE(back.type() == CV_32FC3);
  CHECK(maxAbsDiff(back, img) < 1e-6);
  // No temporary sibling left behind.
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  CHECK(files == 1);
}

TEST_CASE("readImage converts an OpenCV BGR file to RGB", "[io][image]") {
  const auto dir = freshTempDir("io_bgr");
  cv::Mat bgr(2, 2, CV_8UC3, cv::Scalar(10, 20, 250));  // B=10 G=20 R=250
  REQUIRE(cv::imwrite((dir / "b.png").string(), bgr));
  const cv::Mat rgb = readImage(dir / "b.png");
  const auto p = rgb.at<cv::Vec3f>(1, 1);
  CHECK(p[0] == Approx(250.0 / 255.0));
  CHECK(p[1] == Approx(20.0 / 255.0));
  CHECK(p[2] == Approx(10.0 / 255.0));
}

TEST_CASE("16-bit PNG and TIFF keep 16-bit precision", "[io][image]") {
  const auto dir = freshTempDir("io_16bit");
  cv::Mat img(3, 4, CV_32FC3);
  cv::randu(img, 0.0f, 1.0f);
  ImageWriteOptions opt;
  opt.sixteen_bit = true;
  for (const char* name : {"a.png", "a.tif"}) {
    writeImage(dir / name, img, opt);
    CHECK(cv::imread((dir / name).string(), cv::IMREAD_UNCHANGED).depth() == CV_16U);
    const cv::Mat back = readImage(dir / name);
    CHECK(maxAbsDiff(back, img) <= 0.5 / 65535.0 + 1e-7);
  }
  writeImage(dir / "b.tiff", img);  // 8-bit by default
  CHECK(maxAbsDiff(readImage(dir / "b.tiff"), img) <= 0.5 / 255.0 + 1e-6);
  CHECK(maxAbsDiff(readImage(dir / "b.tiff"), img) > 0.5 / 65535.0);
}

TEST_CASE("writeImage accepts 8-bit input and clamps floats", "[io][image]") {
  const auto dir = freshTempDir("io_8u");
  cv::Mat u8(2, 3, CV_8UC1, cv::Scalar(51));
  writeImage(dir / "g.png", u8);
  const cv::Mat g = readImage(dir / "g.png");
  REQUIRE(g.type() == CV_32FC1);
  CHECK(g.at<float>(1, 2) == Approx(0.2));
  cv::Mat f(1, 2, CV_32FC1);
  f.at<float>(0, 0) = -3.0f;
  f.at<float>(0, 1) = 7.0f;
  writeImage(dir / "c.png", f);
  const cv::Mat c = readImage(dir / "c.png");
  CHECK(c.at<float>(0, 0) == 0.0f);
  CHECK(c.at<float>(0, 1) == 1.0f);
}

TEST_CASE("alpha handling and forced channel counts", "[io][image]") {
  const auto dir = freshTempDir("io_alpha");
  const cv::Mat rgba = gradientRgb(4);
  writeImage(dir / "a.png", rgba);
  const cv::Mat kept = readImage(dir / "a.png");
  REQUIRE(kept.type() == CV_32FC4);
  CHECK(maxAbsDiff(kept, rgba) < 1e-6);

  ImageReadOptions drop;
  drop.keep_alpha = false;
  const cv::Mat rgb = readImage(dir / "a.png", drop);
  REQUIRE(rgb.type() == CV_32FC3);
  CHECK(rgb.at<cv::Vec3f>(2, 3)[0] == Approx(rgba.at<cv::Vec4f>(2, 3)[0]));

  ImageReadOptions gray;
  gray.channels = 1;
  const cv::Mat g = readImage(dir / "a.png", gray);
  REQUIRE(g.type() == CV_32FC1);
  const auto p = rgba.at<cv::Vec4f>(4, 6);
  CHECK(g.at<float>(4, 6) == Approx(0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]).margin(2e-3));

  writeImage(dir / "g.png", g);
  const cv::Mat g1 = readImage(dir / "g.png");
  CHECK(g1.channels() == 1);  // grayscale file -> 1 channel
  ImageReadOptions four;
  four.channels = 4;
  const cv::Mat g4 = readImage(dir / "g.png", four);
  REQUIRE(g4.type() == CV_32FC4);
  CHECK(g4.at<cv::Vec4f>(1, 1)[3] == 1.0f);
  CHECK(g4.at<cv::Vec4f>(1, 1)[0] == g4.at<cv::Vec4f>(1, 1)[2]);
  ImageReadOptions three;
  three.channels = 3;
  CHECK(readImage(dir / "g.png", three).type() == CV_32FC3);
}

TEST_CASE("JPEG round trip is close and drops alpha", "[io][image]") {
  const auto dir = freshTempDir("io_jpeg");
  cv::Mat img(16, 16, CV_32FC3, cv::Scalar(0.8, 0.4, 0.1));  // R G B
  writeImage(dir / "a.jpg", img);
  const cv::Mat back = readImage(dir / "a.jpg");
  REQUIRE(back.type() == CV_32FC3);
  const auto p = back.at<cv::Vec3f>(8, 8);
  CHECK(p[0] == Approx(0.8).margin(0.03));
  CHECK(p[1] == Approx(0.4).margin(0.03));
  CHECK(p[2] == Approx(0.1).margin(0.03));
  writeImage(dir / "b.jpeg", gradientRgb(4));
  CHECK(readImage(dir / "b.jpeg").channels() == 3);
}

TEST_CASE("EXR through readImage/writeImage keeps float values unclamped", "[io][image][exr]") {
  const auto dir = freshTempDir("io_img_exr");
  cv::Mat img = gradientRgb();
  img.at<cv::Vec3f>(0, 0) = cv::Vec3f(2.5f, -1.0f, 100.0f);
  writeImage(dir / "a.exr", img);
  const cv::Mat back = readImage(dir / "a.exr");
  REQUIRE(back.type() == CV_32FC3);
  CHECK(maxAbsDiff(back, img) == 0.0);
}

TEST_CASE("readImage rejects bad files with InvalidInput naming the path", "[io][image]") {
  const auto dir = freshTempDir("io_bad_images");
  writeImage(dir / "good.png", gradientRgb());
  writeImage(dir / "good.jpg", gradientRgb());
  const std::string png = readBytes(dir / "good.png");
  const std::string jpg = readBytes(dir / "good.jpg");

  REQUIRE_INVALID_INPUT(readImage(dir / "missing.png"), "does not exist");
  REQUIRE_INVALID_INPUT(readImage(dir), "directory");
  writeBytes(dir / "empty.png", "");
  REQUIRE_INVALID_INPUT(readImage(dir / "empty.png"), "empty");
  writeBytes(dir / "text.png", "this is not an image\n");
  REQUIRE_INVALID_INPUT(readImage(dir / "text.png"), "not a recognised image");
  writeBytes(dir / "trunc.png", png.substr(0, png.size() / 2));
  REQUIRE_INVALID_INPUT(readImage(dir / "trunc.png"), "truncated PNG");
  writeBytes(dir / "trunc.jpg", jpg.substr(0, jpg.size() / 2));
  REQUIRE_INVALID_INPUT(readImage(dir / "trunc.jpg"), "truncated JPEG");
  // A PNG header followed by garbage, with an IEND so only the decoder can tell.
  writeBytes(dir / "garbage.png", png.substr(0, 16) + std::string(200, '\x5a') + "IEND");
  REQUIRE_INVALID_INPUT(readImage(dir / "garbage.png"), "corrupt");
  try {
    readImage(dir / "trunc.png");
  } catch (const InvalidInput& e) {
    CHECK(e.subject() == (dir / "trunc.png").string());
  }
  ImageReadOptions bad;
  bad.channels = 2;
  REQUIRE_THROWS_AS(readImage(dir / "good.png", bad), InvalidArgument);
}

TEST_CASE("writeImage rejects unknown extensions and bad images", "[io][image]") {
  const auto dir = freshTempDir("io_bad_write");
  REQUIRE_INVALID_INPUT(writeImage(dir / "a.gif", gradientRgb()), "unsupported image extension");
  CHECK_FALSE(fs::exists(dir / "a.gif"));
  REQUIRE_THROWS_AS(writeImage(dir / "a.png", cv::Mat()), InvalidArgument);
  REQUIRE_THROWS_AS(writeImage(dir / "a.png", cv::Mat(2, 2, CV_32FC2)), InvalidArgument);
  ImageWriteOptions opt;
  opt.jpeg_quality = 0;
  REQUIRE_THROWS_AS(writeImage(dir / "a.jpg", gradientRgb(), opt), InvalidArgument);
  CHECK(fs::is_empty(dir));
}

TEST_CASE("readMask uses alpha when present, else luminance", "[io][image][mask]") {
  const auto dir = freshTempDir("io_mask");
  // Alpha mask: opaque left half, colour irrelevant.
  cv::Mat rgba(4, 6, CV_32FC4, cv::Scalar(0, 0, 0, 0));
  rgba(cv::Rect(0, 0, 3, 4)).setTo(cv::Scalar(0.1, 0.1, 0.1, 1.0));
  writeImage(dir / "alpha.png", rgba);
  const cv::Mat m = readMask(dir / "alpha.png");
  REQUIRE(m.type() == CV_8UC1);
  CHECK(cv::countNonZero(m) == 12);
  CHECK(m.at<uchar>(0, 0) == 255);
  CHECK(m.at<uchar>(0, 5) == 0);

  // Gray mask: bright pixels are set.
  cv::Mat gray(4, 6, CV_8UC1, cv::Scalar(0));
  gray.at<uchar>(1, 1) = 200;
  gray.at<uchar>(2, 2) = 100;  // below 0.5
  writeImage(dir / "gray.png", gray);
  const cv::Mat g = readMask(dir / "gray.png");
  CHECK(cv::countNonZero(g) == 1);
  CHECK(g.at<uchar>(1, 1) == 255);

  // Opaque RGBA (constant alpha): luminance decides.
  cv::Mat opaque(4, 6, CV_32FC4, cv::Scalar(0, 0, 0, 1));
  opaque.at<cv::Vec4f>(3, 4) = cv::Vec4f(1, 1, 1, 1);
  writeImage(dir / "opaque.png", opaque);
  CHECK(cv::countNonZero(readMask(dir / "opaque.png")) == 1);

  writeImage(dir / "black.png", cv::Mat(3, 3, CV_8UC3, cv::Scalar(0, 0, 0)));
  REQUIRE_INVALID_INPUT(readMask(dir / "black.png"), "mask is empty");
  REQUIRE_INVALID_INPUT(readMask(dir / "none.png"), "does not exist");
}

TEST_CASE("real photos decode", "[io][image][data]") {
  RETEX_REQUIRE_DATA(data, "photos/skimage_coffee.png");
  const cv::Mat img = readImage(data / "photos/skimage_coffee.png");
  CHECK(img.type() == CV_32FC3);
  CHECK(img.cols > 100);
  double lo = 0, hi = 0;
  cv::minMaxLoc(img.reshape(1), &lo, &hi);
  CHECK(lo >= 0.0);
  CHECK(hi <= 1.0);
  if (fs::exists(data / "photos/opencv_fruits.jpg")) {
    CHECK(readImage(data / "photos/opencv_fruits.jpg").channels() == 3);
  }
}

namespace {

// OpenCV's own decoding of a file, in the project convention (float, RGB(A) order).
cv::Mat openCvRead(const fs::path& path) {
  // JPEG: ANYCOLOR | ANYDEPTH, as UNCHANGED would ignore the EXIF orientation.
  const bool jpeg = path.extension() == ".jpg";
  cv::Mat m = cv::imread(path.string(), jpeg ? cv::IMREAD_ANYCOLOR | cv::IMREAD_ANYDEPTH : cv::IMREAD_UNCHANGED);
  REQUIRE(!m.empty());
  if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
  if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2RGBA);
  return detail::toFloatRgb(m);
}

}  // namespace

TEST_CASE("the PNG, JPEG and TIFF codecs decode what OpenCV wrote as OpenCV does", "[io][image]") {
  const auto dir = freshTempDir("io_codecs_vs_opencv");
  cv::RNG rng(7);
  struct Case {
    std::string name;
    int type;
    std::vector<int> params;
  };
  const std::vector<Case> cases{{"g8.png", CV_8UC1, {}},         {"g16.png", CV_16UC1, {}},
                                {"c16.png", CV_16UC3, {}},       {"c8a.png", CV_8UC4, {}},
                                {"bilevel.png", CV_8UC1, {cv::IMWRITE_PNG_BILEVEL, 1}},
                                {"c8.jpg", CV_8UC3, {cv::IMWRITE_JPEG_QUALITY, 80}},
                                {"g8.jpg", CV_8UC1, {}},         {"g8.tif", CV_8UC1, {}},
                                {"c16.tif", CV_16UC3, {}},       {"c8a.tif", CV_8UC4, {}},
                                {"f32.tif", CV_32FC3, {}}};
  for (const Case& c : cases) {
    CAPTURE(c.name);
    // Odd sizes, smooth content plus noise (JPEG blocks, PNG filters, TIFF strips all exercised).
    cv::Mat img(37, 53, c.type);
    rng.fill(img, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(c.type) == CV_16U ? 65535 : CV_MAT_DEPTH(c.type) == CV_32F ? 1 : 255);
    if (c.name == "bilevel.png") img = (img > 127);
    REQUIRE(cv::imwrite((dir / c.name).string(), img, c.params));
    const cv::Mat ours = readImage(dir / c.name), theirs = openCvRead(dir / c.name);
    REQUIRE(ours.size() == theirs.size());
    REQUIRE(ours.channels() == theirs.channels());
    CHECK(maxAbsDiff(ours, theirs) == 0.0);
  }
}

TEST_CASE("files the codecs write decode in OpenCV to the same values", "[io][image]") {
  const auto dir = freshTempDir("io_codecs_written");
  for (int channels : {1, 3, 4}) {
    const cv::Mat img = gradientRgb(channels == 1 ? 3 : channels);
    cv::Mat src = img;
    if (channels == 1) cv::cvtColor(img, src, cv::COLOR_RGB2GRAY);
    for (const char* ext : {".png", ".tif"})
      for (bool sixteen : {false, true}) {
        const fs::path p = dir / (std::to_string(channels) + (sixteen ? "_16" : "_8") + ext);
        ImageWriteOptions o;
        o.sixteen_bit = sixteen;
        writeImage(p, src, o);
        CAPTURE(p.filename().string());
        if (channels == 4 && std::string(ext) == ".tif") {
          // OpenCV reads 8-bit RGBA TIFF through libtiff's RGBA interface, which premultiplies
          // unassociated alpha; the file stores straight colour, as the tag says.
          CHECK(maxAbsDiff(readImage(p), src) <= (sixteen ? 0.5 / 65535.0 : 0.5 / 255.0) + 1e-6);
          continue;
        }
        const cv::Mat back = openCvRead(p);
        CHECK(back.channels() == channels);
        CHECK(maxAbsDiff(back, src) <= (sixteen ? 0.5 / 65535.0 : 0.5 / 255.0) + 1e-6);
        CHECK(maxAbsDiff(readImage(p), back) == 0.0);
      }
  }
  writeImage(dir / "c.jpg", gradientRgb());
  CHECK(maxAbsDiff(readImage(dir / "c.jpg"), openCvRead(dir / "c.jpg")) == 0.0);
}

TEST_CASE("JPEG EXIF orientation is applied as OpenCV applies it", "[io][image]") {
  const auto dir = freshTempDir("io_exif");
  cv::Mat img(6, 10, CV_8UC3);
  cv::RNG(3).fill(img, cv::RNG::UNIFORM, 0, 255);
  std::vector<uchar> plain;
  REQUIRE(cv::imencode(".jpg", img, plain, {cv::IMWRITE_JPEG_QUALITY, 100}));
  for (int orientation = 1; orientation <= 8; ++orientation) {
    // An APP1 segment right after SOI: "Exif\0\0", a little-endian TIFF header, IFD0 with
    // one entry (0x0112 Orientation, SHORT, 1 value).
    std::string app1("Exif\0\0", 6);
    app1 += std::string("II*\0\x08\0\0\0", 8);
    app1 += std::string("\x01\0", 2);
    app1 += std::string("\x12\x01\x03\0\x01\0\0\0", 8);
    app1 += char(orientation);
    app1 += std::string("\0\0\0", 3);
    app1 += std::string("\0\0\0\0", 4);
    const std::size_t len = app1.size() + 2;
    std::string bytes(reinterpret_cast<const char*>(plain.data()), 2);
    bytes += "\xff\xe1";
    bytes += char(len >> 8);
    bytes += char(len & 0xff);
    bytes += app1;
    bytes.append(reinterpret_cast<const char*>(plain.data()) + 2, plain.size() - 2);
    const fs::path p = dir / ("o" + std::to_string(orientation) + ".jpg");
    writeBytes(p, bytes);
    CAPTURE(orientation);
    CHECK(detail::exifOrientation(app1) == orientation);
    const cv::Mat ours = readImage(p), theirs = openCvRead(p);
    REQUIRE(ours.size() == theirs.size());
    CHECK(ours.size() == (orientation >= 5 ? cv::Size(6, 10) : cv::Size(10, 6)));
    CHECK(maxAbsDiff(ours, theirs) == 0.0);
  }
}

TEST_CASE("corrupt JPEG and TIFF data is rejected with InvalidInput", "[io][image]") {
  const auto dir = freshTempDir("io_corrupt_codecs");
  writeImage(dir / "good.jpg", gradientRgb());
  writeImage(dir / "good.tif", gradientRgb());
  const std::string jpg = readBytes(dir / "good.jpg"), tif = readBytes(dir / "good.tif");
  // SOI, then garbage, then an EOI so only the decoder can tell.
  writeBytes(dir / "garbage.jpg", jpg.substr(0, 4) + std::string(300, '\x5a') + "\xff\xd9");
  REQUIRE_INVALID_INPUT(readImage(dir / "garbage.jpg"), "corrupt");
  writeBytes(dir / "garbage.tif", tif.substr(0, 8) + std::string(64, '\x7f'));
  REQUIRE_INVALID_INPUT(readImage(dir / "garbage.tif"), "corrupt");
  writeBytes(dir / "header.tif", tif.substr(0, 4));
  REQUIRE_INVALID_INPUT(readImage(dir / "header.tif"), "corrupt");
  // decodeImage from memory names its subject.
  REQUIRE_INVALID_INPUT(decodeImage(std::string_view("not an image"), "memory sample"), "not a recognised image");
}

namespace {

// A PNG written with libpng directly (palette with transparency, or Adam7-interlaced RGB):
// layouts OpenCV's writer does not produce.
std::string libpngFile(bool palette, bool interlaced) {
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) return {};
  png_set_write_fn(
      png, &out, [](png_structp p, png_bytep d, png_size_t n) {
        static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<const char*>(d), n);
      },
      nullptr);
  const int w = 9, h = 7;
  png_set_IHDR(png, info, w, h, 8, palette ? PNG_COLOR_TYPE_PALETTE : PNG_COLOR_TYPE_RGB,
               interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_color colours[3] = {{255, 0, 0}, {0, 128, 0}, {10, 20, 250}};
  png_byte alpha[3] = {255, 64, 0};
  if (palette) {
    png_set_PLTE(png, info, colours, 3);
    png_set_tRNS(png, info, alpha, 3, nullptr);
  }
  png_write_info(png, info);
  std::vector<png_byte> rows(std::size_t(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      png_byte* px = &rows[(std::size_t(y) * w + x) * 3];
      if (palette) {
        px[0] = png_byte((x + y) % 3);
      } else {
        px[0] = png_byte(x * 20);
        px[1] = png_byte(y * 30);
        px[2] = png_byte(200 - x * 10);
      }
    }
  std::vector<png_bytep> ptrs(h);
  for (int y = 0; y < h; ++y) ptrs[std::size_t(y)] = &rows[std::size_t(y) * w * (palette ? 1 : 3)];
  if (palette)  // one byte per pixel: repack
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) rows[std::size_t(y) * w + x] = png_byte((x + y) % 3);
  png_write_image(png, ptrs.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

}  // namespace

TEST_CASE("palette, transparent and interlaced PNGs and tiled TIFFs decode", "[io][image]") {
  const auto dir = freshTempDir("io_png_tiff_layouts");
  writeBytes(dir / "palette.png", libpngFile(true, false));
  const cv::Mat pal = readImage(dir / "palette.png");
  REQUIRE(pal.channels() == 4);  // tRNS -> alpha
  CHECK(pal.at<cv::Vec4f>(0, 0) == cv::Vec4f(1, 0, 0, 1));
  CHECK(pal.at<cv::Vec4f>(0, 1)[1] == Approx(128 / 255.0));
  CHECK(pal.at<cv::Vec4f>(0, 1)[3] == Approx(64 / 255.0));
  CHECK(pal.at<cv::Vec4f>(0, 2)[3] == 0.0f);
  CHECK(maxAbsDiff(pal, openCvRead(dir / "palette.png")) == 0.0);
  writeBytes(dir / "adam7.png", libpngFile(false, true));
  const cv::Mat ad = readImage(dir / "adam7.png");
  REQUIRE(ad.size() == cv::Size(9, 7));
  CHECK(ad.at<cv::Vec3f>(6, 8)[0] == Approx(160 / 255.0));
  CHECK(ad.at<cv::Vec3f>(6, 8)[1] == Approx(180 / 255.0));
  CHECK(maxAbsDiff(ad, openCvRead(dir / "adam7.png")) == 0.0);

  // 16-bit RGB in 16x16 tiles over a 37x21 image (edge tiles clipped).
  cv::Mat img(21, 37, CV_16UC3);
  cv::RNG(5).fill(img, cv::RNG::UNIFORM, 0, 65535);
  const std::string path = (dir / "tiled.tif").string();
  TIFF* tif = TIFFOpen(path.c_str(), "w");
  REQUIRE(tif != nullptr);
  TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, 37u);
  TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 21u);
  TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 3);
  TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16);
  TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_RGB);
  TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
  TIFFSetField(tif, TIFFTAG_TILEWIDTH, 16u);
  TIFFSetField(tif, TIFFTAG_TILELENGTH, 16u);
  cv::Mat tile(16, 16, CV_16UC3);
  for (int ty = 0; ty < 21; ty += 16)
    for (int tx = 0; tx < 37; tx += 16) {
      tile.setTo(0);
      const cv::Rect r(tx, ty, std::min(16, 37 - tx), std::min(16, 21 - ty));
      img(r).copyTo(tile(cv::Rect(0, 0, r.width, r.height)));
      REQUIRE(TIFFWriteTile(tif, tile.data, std::uint32_t(tx), std::uint32_t(ty), 0, 0) >= 0);
    }
  TIFFClose(tif);
  const cv::Mat back = readImage(dir / "tiled.tif");
  REQUIRE(back.size() == img.size());
  CHECK(maxAbsDiff(back, detail::toFloatRgb(img)) == 0.0);
}

TEST_CASE("CMYK JPEGs decode to RGB as OpenCV decodes them", "[io][image]") {
  const auto dir = freshTempDir("io_cmyk");
  const int w = 19, h = 11;
  std::vector<unsigned char> cmyk(std::size_t(w) * h * 4);
  cv::RNG rng(9);
  for (auto& v : cmyk) v = static_cast<unsigned char>(rng.uniform(0, 256));
  jpeg_compress_struct cinfo;
  jpeg_error_mgr err;
  cinfo.err = jpeg_std_error(&err);
  jpeg_create_compress(&cinfo);
  unsigned char* mem = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&cinfo, &mem, &size);
  cinfo.image_width = w;
  cinfo.image_height = h;
  cinfo.input_components = 4;
  cinfo.in_color_space = JCS_CMYK;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, 95, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = &cmyk[std::size_t(cinfo.next_scanline) * w * 4];
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  writeBytes(dir / "cmyk.jpg", std::string(reinterpret_cast<const char*>(mem), size));
  std::free(mem);
  const cv::Mat ours = readImage(dir / "cmyk.jpg");
  REQUIRE(ours.channels() == 3);
  REQUIRE(ours.size() == cv::Size(w, h));
  CHECK(maxAbsDiff(ours, openCvRead(dir / "cmyk.jpg")) == 0.0);
}
