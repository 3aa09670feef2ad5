// Writes the image and OpenEXR seeds of tests/fuzz/corpus (fuzz_image, fuzz_exr):
//   fuzz_make_seeds <tests/fuzz/corpus>
// Small files (<= 16x16 pixels) in the layouts the decoders handle: PNG 8/16-bit gray,
// RGB, RGBA, palette+tRNS, Adam7; JPEG gray, RGB, CMYK, progressive, EXIF-rotated;
// TIFF LZW 8/16-bit, tiled, float, palette; EXR FLOAT/HALF/UINT, scanline and tiled,
// each compression. The mesh and camera seeds are plain text/binary files written by
// tests/fuzz/make_seeds.py. Built with RETEX_FUZZ=ON (target fuzz_make_seeds).
// Video seeds (fuzz_video): an H.264 MP4 written by io::openFrameSink (16x16, 4 frames, a key
// frame every 2), a 4:2:0 Y4M and an uncompressed AVI (8x8, 3 frames), both built byte by byte.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <jpeglib.h>
#include <png.h>
#include <tiffio.h>

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfTiledOutputFile.h>
#include <opencv2/core.hpp>

#include "io/exr.h"
#include "io/image.h"
#include "io/video.h"

namespace fs = std::filesystem;

namespace {

void save(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

cv::Mat pattern(int rows, int cols, int type) {
  cv::Mat m(rows, cols, type);
  cv::RNG(7).fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65535 : CV_MAT_DEPTH(type) == CV_8U ? 255 : 1);
  return m;
}

std::string pngPalette(bool palette, bool interlaced) {
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) std::abort();
  png_set_write_fn(
      png, &out,
      [](png_structp p, png_bytep d, png_size_t n) {
        static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<const char*>(d), n);
      },
      nullptr);
  const int w = 9, h = 7, bytes = palette ? 1 : 3;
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
  std::vector<png_byte> rows(std::size_t(w) * h * bytes);
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = png_byte(palette ? i % 3 : i * 7);
  std::vector<png_bytep> ptrs(h);
  for (int y = 0; y < h; ++y) ptrs[std::size_t(y)] = &rows[std::size_t(y) * w * bytes];
  png_write_image(png, ptrs.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

std::string jpeg(int components, J_COLOR_SPACE space, bool progressive) {
  const int w = 12, h = 10;
  std::vector<unsigned char> px(std::size_t(w) * h * components);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<unsigned char>(i * 13);
  jpeg_compress_struct cinfo;
  jpeg_error_mgr err;
  cinfo.err = jpeg_std_error(&err);
  jpeg_create_compress(&cinfo);
  unsigned char* mem = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&cinfo, &mem, &size);
  cinfo.image_width = w;
  cinfo.image_height = h;
  cinfo.input_components = components;
  cinfo.in_color_space = space;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, 90, TRUE);
  if (progressive) jpeg_simple_progression(&cinfo);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = &px[std::size_t(cinfo.next_scanline) * w * components];
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  std::string out(reinterpret_cast<const char*>(mem), size);
  std::free(mem);
  return out;
}

// A JPEG with an EXIF APP1 block (little-endian TIFF, one IFD entry: Orientation = 6).
std::string jpegExif(const std::string& plain) {
  const std::string tiff = std::string("II*\0\x08\0\0\0", 8) + std::string("\x01\0", 2) +
                           std::string("\x12\x01\x03\0\x01\0\0\0\x06\0\0\0", 12) + std::string(4, '\0');
  const std::string body = std::string("Exif\0\0", 6) + tiff;
  const std::size_t len = body.size() + 2;
  const std::string app1 = std::string("\xff\xe1", 2) + char(len >> 8) + char(len & 0xff) + body;
  return plain.substr(0, 2) + app1 + plain.substr(2);
}

void tiffFile(const fs::path& path, bool tiled, bool floats, bool palette) {
  TIFF* tif = TIFFOpen(path.c_str(), "w");
  const std::uint32_t w = 13, h = 9;
  const int spp = palette ? 1 : 3, bps = floats ? 32 : 8;
  TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, w);
  TIFFSetField(tif, TIFFTAG_IMAGELENGTH, h);
  TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, spp);
  TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, bps);
  TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, floats ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT);
  TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, palette ? PHOTOMETRIC_PALETTE : PHOTOMETRIC_RGB);
  TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
  TIFFSetField(tif, TIFFTAG_COMPRESSION, floats ? COMPRESSION_ADOBE_DEFLATE : COMPRESSION_PACKBITS);
  if (palette) {
    std::vector<std::uint16_t> r(256), g(256), b(256);
    for (int i = 0; i < 256; ++i) r[i] = std::uint16_t(i * 257), g[i] = std::uint16_t((255 - i) * 257), b[i] = 0;
    TIFFSetField(tif, TIFFTAG_COLORMAP, r.data(), g.data(), b.data());
  }
  const std::size_t px = std::size_t(spp) * bps / 8;
  if (tiled) {
    TIFFSetField(tif, TIFFTAG_TILEWIDTH, 16u);
    TIFFSetField(tif, TIFFTAG_TILELENGTH, 16u);
    std::vector<unsigned char> tile(16 * 16 * px);
    for (std::size_t i = 0; i < tile.size(); ++i) tile[i] = static_cast<unsigned char>(i * 3);
    if (floats)
      for (std::size_t i = 0; i < tile.size() / 4; ++i) reinterpret_cast<float*>(tile.data())[i] = float(i) / 700;
    TIFFWriteTile(tif, tile.data(), 0, 0, 0, 0);
  } else {
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 4u);
    std::vector<unsigned char> row(w * px);
    for (std::uint32_t y = 0; y < h; ++y) {
      for (std::size_t i = 0; i < row.size(); ++i) row[i] = static_cast<unsigned char>(i * 5 + y);
      if (floats)
        for (std::size_t i = 0; i < row.size() / 4; ++i) reinterpret_cast<float*>(row.data())[i] = float(i + y) / 50;
      TIFFWriteScanline(tif, row.data(), y, 0);
    }
  }
  TIFFClose(tif);
}

// An EXR with channels `names` of `type`, `compression`, scanline or 16x16 tiles.
void exrFile(const fs::path& path, const std::vector<std::string>& names, Imf::PixelType type,
             Imf::Compression compression, bool tiled) {
  const int w = 11, h = 7;
  Imf::Header header(w, h);
  header.compression() = compression;
  for (const auto& n : names) header.channels().insert(n, Imf::Channel(type));
  std::vector<std::vector<float>> f(names.size(), std::vector<float>(w * h));
  std::vector<std::vector<half>> hf(names.size(), std::vector<half>(w * h));
  std::vector<std::vector<unsigned>> u(names.size(), std::vector<unsigned>(w * h));
  Imf::FrameBuffer frame;
  for (std::size_t c = 0; c < names.size(); ++c) {
    for (int i = 0; i < w * h; ++i) {
      f[c][i] = float(i) / 10 - float(c);
      hf[c][i] = half(f[c][i]);
      u[c][i] = unsigned(i * (c + 1));
    }
    char* base = type == Imf::FLOAT ? reinterpret_cast<char*>(f[c].data())
                 : type == Imf::HALF ? reinterpret_cast<char*>(hf[c].data())
                                     : reinterpret_cast<char*>(u[c].data());
    const std::size_t size = type == Imf::HALF ? 2 : 4;
    frame.insert(names[c], Imf::Slice(type, base, size, size * w));
  }
  if (tiled) {
    header.setTileDescription(Imf::TileDescription(8, 8, Imf::ONE_LEVEL));
    Imf::TiledOutputFile file(path.c_str(), header);
    file.setFrameBuffer(frame);
    file.writeTiles(0, file.numXTiles() - 1, 0, file.numYTiles() - 1);
  } else {
    Imf::OutputFile file(path.c_str(), header);
    file.setFrameBuffer(frame);
    file.writePixels(h);
  }
}

// Little-endian fields for the AVI writer.
void le32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s += char((v >> (8 * i)) & 0xff);
}
void le16(std::string& s, std::uint16_t v) {
  s += char(v & 0xff);
  s += char(v >> 8);
}
std::string chunk(const char* id, const std::string& body) {
  std::string c(id, 4);
  le32(c, std::uint32_t(body.size()));
  c += body;
  if (body.size() % 2) c += '\0';
  return c;
}
std::string list(const char* type, const std::string& body) { return chunk("LIST", std::string(type, 4) + body); }

// An AVI of `frames` uncompressed 24-bit 8x8 frames (BITMAPINFOHEADER, bottom-up rows) with an idx1 index.
std::string rawAvi(int frames) {
  const int w = 8, h = 8, frame_bytes = w * h * 3;
  std::string avih;
  for (std::uint32_t v : {40000u, std::uint32_t(frame_bytes * 25), 0u, 0x10u, std::uint32_t(frames), 0u, 1u,
                          std::uint32_t(frame_bytes), std::uint32_t(w), std::uint32_t(h), 0u, 0u, 0u, 0u})
    le32(avih, v);
  std::string strh = "vidsDIB ";
  le32(strh, 0);
  le16(strh, 0);
  le16(strh, 0);
  for (std::uint32_t v : {0u, 1u, 25u, 0u, std::uint32_t(frames), std::uint32_t(frame_bytes), 0xffffffffu, 0u}) le32(strh, v);
  for (int v : {0, 0, w, h}) le16(strh, std::uint16_t(v));
  std::string strf;
  le32(strf, 40);
  le32(strf, w);
  le32(strf, h);
  le16(strf, 1);
  le16(strf, 24);
  for (std::uint32_t v : {0u, std::uint32_t(frame_bytes), 0u, 0u, 0u, 0u}) le32(strf, v);
  const std::string hdrl = list("hdrl", chunk("avih", avih) + list("strl", chunk("strh", strh) + chunk("strf", strf)));
  std::string movi, idx1;
  for (int f = 0; f < frames; ++f) {
    std::string data(size_t(frame_bytes), '\0');
    for (int i = 0; i < frame_bytes; ++i) data[size_t(i)] = char((i * 7 + f * 40) & 0xff);
    idx1 += "00db";
    le32(idx1, 0x10);                                // AVIIF_KEYFRAME
    le32(idx1, std::uint32_t(4 + movi.size()));      // offset from the 'movi' fourcc
    le32(idx1, std::uint32_t(frame_bytes));
    movi += chunk("00db", data);
  }
  const std::string body = "AVI " + hdrl + list("movi", movi) + chunk("idx1", idx1);
  std::string riff = "RIFF";
  le32(riff, std::uint32_t(body.size()));
  return riff + body;
}

// A YUV4MPEG2 stream: 8x8 4:2:0, 3 frames at 25 fps.
std::string y4m() {
  std::string s = "YUV4MPEG2 W8 H8 F25:1 Ip A1:1 C420jpeg\n";
  for (int f = 0; f < 3; ++f) {
    s += "FRAME\n";
    for (int i = 0; i < 8 * 8 + 2 * 4 * 4; ++i) s += char(16 + ((i * 5 + f * 30) % 220));
  }
  return s;
}

void videoSeeds(const fs::path& root) {
  const fs::path dir = root / "fuzz_video";
  fs::create_directories(dir);
  retex::io::VideoWriteOptions o;
  o.fps = 1;  // a key frame every 2 frames
  o.crf = 30;
  o.preset = "ultrafast";
  auto sink = retex::io::openFrameSink(dir / "h264_16x16_4frames.mp4", {16, 16}, o);
  for (int t = 0; t < 4; ++t) {
    cv::Mat f(16, 16, CV_8UC3);
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) f.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(x * 16), uchar(y * 16), uchar(t * 60));
    sink->write(f);
  }
  sink->close();
  save(dir / "yuv420_8x8_3frames.y4m", y4m());
  save(dir / "raw_bgr24_8x8_3frames.avi", rawAvi(3));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds <tests/fuzz/corpus>\n");
    return 2;
  }
  const fs::path root = argv[1];
  videoSeeds(root);
  const fs::path img = root / "fuzz_image", exr = root / "fuzz_exr";
  fs::create_directories(img);
  fs::create_directories(exr);
  using retex::io::writeImage;
  retex::io::ImageWriteOptions sixteen;
  sixteen.sixteen_bit = true;
  writeImage(img / "gray8.png", pattern(8, 8, CV_8UC1));
  writeImage(img / "rgb16.png", pattern(6, 5, CV_8UC3), sixteen);
  writeImage(img / "rgba8.png", pattern(7, 4, CV_8UC4));
  save(img / "palette_trns.png", pngPalette(true, false));
  save(img / "adam7.png", pngPalette(false, true));
  save(img / "gray.jpg", jpeg(1, JCS_GRAYSCALE, false));
  const std::string rgb = jpeg(3, JCS_RGB, false);
  save(img / "rgb.jpg", rgb);
  save(img / "progressive.jpg", jpeg(3, JCS_RGB, true));
  save(img / "cmyk.jpg", jpeg(4, JCS_CMYK, false));
  save(img / "exif_rot6.jpg", jpegExif(rgb));
  writeImage(img / "rgb8_lzw.tif", pattern(6, 7, CV_8UC3));
  writeImage(img / "gray16_lzw.tif", pattern(5, 6, CV_8UC1), sixteen);
  writeImage(img / "rgba8_lzw.tif", pattern(4, 4, CV_8UC4));
  tiffFile(img / "tiled_float.tif", true, true, false);
  tiffFile(img / "strips_float.tif", false, true, false);
  tiffFile(img / "palette_packbits.tif", false, false, true);

  retex::io::writeExr(exr / "rgb_float_zip.exr", pattern(5, 6, CV_32FC3), {"R", "G", "B"});
  retex::io::writeExr(exr / "y_float_zip.exr", pattern(4, 3, CV_32FC1), {"Y"});
  exrFile(exr / "rgba_half_piz.exr", {"R", "G", "B", "A"}, Imf::HALF, Imf::PIZ_COMPRESSION, false);
  exrFile(exr / "rgb_half_rle.exr", {"R", "G", "B"}, Imf::HALF, Imf::RLE_COMPRESSION, false);
  exrFile(exr / "y_uint_none.exr", {"Y"}, Imf::UINT, Imf::NO_COMPRESSION, false);
  exrFile(exr / "xyz_float_zips.exr", {"X", "Y", "Z"}, Imf::FLOAT, Imf::ZIPS_COMPRESSION, false);
  exrFile(exr / "rgb_half_pxr24_tiled.exr", {"R", "G", "B"}, Imf::HALF, Imf::PXR24_COMPRESSION, true);
  exrFile(exr / "ya_half_b44.exr", {"A", "Y"}, Imf::HALF, Imf::B44_COMPRESSION, false);
  exrFile(exr / "rgb_half_dwaa_tiled.exr", {"R", "G", "B"}, Imf::HALF, Imf::DWAA_COMPRESSION, true);
  exrFile(exr / "depth_float_zip_tiled.exr", {"depth"}, Imf::FLOAT, Imf::ZIP_COMPRESSION, true);
  return 0;
}
