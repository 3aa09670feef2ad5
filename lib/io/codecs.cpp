#include "io/codecs.h"

// C libraries report errors by longjmp (libpng, libjpeg) or callbacks (libtiff). Each
// *Raw function below holds the setjmp and only trivially destructible locals; everything
// with a destructor lives in the caller's context struct, and the C++ exception is thrown
// by the caller after the C library has returned.
#include <algorithm>
#include <csetjmp>
#include <cstdarg>
#include <cstdlib>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include <jpeglib.h>
#include <jerror.h>  // J_MESSAGE_CODE: the corrupt-data warning codes
#include <png.h>
#include <tiffio.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/memory.h"

namespace retex::io::detail {

namespace fs = std::filesystem;

namespace {

// Largest image a decoder allocates (pixels), against corrupt headers claiming gigapixels.
constexpr std::uint64_t kMaxPixels = std::uint64_t(1) << 30;

// Decoders allocate the whole image from the header's size, so a few corrupt bytes could
// cost gigabytes. No stream expands without bound: the image a header declares (bytes as
// stored) must fit in kSizeSlack + ratio x the input's size. zlib expands at most 1032:1
// (PNG, TIFF deflate); PackBits 64:1; LZW about 1300:1 and Huffman-coded JPEG about
// 1400:1 (1 bit per 8x8 block), so 4096:1 covers the other codecs.
constexpr std::uint64_t kDeflateRatio = 1032, kPackBitsRatio = 64, kCodecRatio = 4096;
constexpr std::uint64_t kSizeSlack = std::uint64_t(64) << 10;

bool fitsInput(std::uint64_t declared_bytes, std::size_t input_bytes, std::uint64_t ratio) {
  return declared_bytes <= kSizeSlack + ratio * std::uint64_t(input_bytes);
}

// Why a decoder must not allocate a w x h image for lack of memory (empty: it may).
// `decoded` is what the decode allocates; readImage converts to float after (4 bytes a
// sample). Called between setjmp and longjmp: no exceptions.
std::string memoryProblem(std::uint64_t w, std::uint64_t h, std::uint64_t decoded, std::uint64_t samples) {
  const std::uint64_t need = decoded + samples * 4;
  const HostMemory m = availableHostMemory();
  if (need > m.available) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "decoding the %llux%llu image needs %s of host memory; %s available (%s)",
                  static_cast<unsigned long long>(w), static_cast<unsigned long long>(h), formatBytes(need).c_str(),
                  formatBytes(m.available).c_str(), m.limit.c_str());
    return buf;
  }
  return {};
}

bool littleEndianHost() {
  const std::uint16_t one = 1;
  unsigned char b = 0;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// ---- PNG ------------------------------------------------------------------------

struct PngContext {
  std::string_view in;
  std::size_t pos = 0;
  std::string out;           // encoder output
  cv::Mat image;             // decoder output / encoder input
  std::vector<png_bytep> rows;
  int compression = 3;
  std::string error;
  std::string refused;  // not enough memory to decode the header's size (memoryProblem)
};

void pngError(png_structp png, png_const_charp message) {
  static_cast<PngContext*>(png_get_error_ptr(png))->error = message ? message : "libpng error";
  png_longjmp(png, 1);
}
void pngWarning(png_structp, png_const_charp) {}

void pngRead(png_structp png, png_bytep out, png_size_t n) {
  auto* c = static_cast<PngContext*>(png_get_io_ptr(png));
  if (n > c->in.size() - c->pos) png_error(png, "unexpected end of data");
  std::memcpy(out, c->in.data() + c->pos, n);
  c->pos += n;
}

void pngWrite(png_structp png, png_bytep data, png_size_t n) {
  static_cast<PngContext*>(png_get_io_ptr(png))->out.append(reinterpret_cast<const char*>(data), n);
}
void pngFlush(png_structp) {}

bool pngDecodeRaw(PngContext* c) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, c, pngError, pngWarning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    return false;
  }
  png_set_read_fn(png, c, pngRead);
  png_read_info(png, info);
  png_uint_32 w = 0, h = 0;
  int bit_depth = 0, color_type = 0;
  png_get_IHDR(png, info, &w, &h, &bit_depth, &color_type, nullptr, nullptr, nullptr);
  if (std::uint64_t(w) * h > kMaxPixels) png_error(png, "image too large");
  // The zlib stream holds a filter byte and the raw row of every row (interlaced: more).
  if (!fitsInput((std::uint64_t(png_get_rowbytes(png, info)) + 1) * h, c->in.size(), kDeflateRatio))
    png_error(png, "image size in the header exceeds what the data can hold (truncated or corrupt)");
  {
    // Memory, once the header is believed: at most 4 channels after expansion.
    const std::uint64_t out_bytes = bit_depth == 16 ? 2 : 1;
    c->refused = memoryProblem(w, h, std::uint64_t(w) * h * 4 * out_bytes, std::uint64_t(w) * h * 4);
    if (!c->refused.empty()) png_error(png, "refused");
  }
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (bit_depth == 16 && littleEndianHost()) png_set_swap(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  const int depth = png_get_bit_depth(png, info) == 16 ? CV_16U : CV_8U;
  c->image.create(int(h), int(w), CV_MAKETYPE(depth, channels));
  c->rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) c->rows[y] = c->image.ptr<png_byte>(int(y));
  png_read_image(png, c->rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

bool pngEncodeRaw(PngContext* c) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, c, pngError, pngWarning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, info ? &info : nullptr);
    return false;
  }
  png_set_write_fn(png, c, pngWrite, pngFlush);
  const int n = c->image.channels();
  const int color = n == 1 ? PNG_COLOR_TYPE_GRAY : n == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGB_ALPHA;
  const bool sixteen = c->image.depth() == CV_16U;
  png_set_IHDR(png, info, png_uint_32(c->image.cols), png_uint_32(c->image.rows), sixteen ? 16 : 8, color,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, c->compression);
  png_write_info(png, info);
  if (sixteen && littleEndianHost()) png_set_swap(png);
  for (int y = 0; y < c->image.rows; ++y) png_write_row(png, c->image.ptr<png_byte>(y));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

// ---- JPEG -----------------------------------------------------------------------

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void jpegErrorExit(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}
void jpegSilent(j_common_ptr) {}

// libjpeg reports damaged data (a truncated file, a header whose size does not match the
// data, bad Huffman codes) as warnings and goes on, filling the rest with grey: for an
// input those are errors. Trace messages (level > 0) and other warnings stay silent.
void jpegWarningsAreErrors(j_common_ptr cinfo, int msg_level) {
  if (msg_level != -1) return;
  switch (cinfo->err->msg_code) {
    case JWRN_JPEG_EOF:
    case JWRN_EXTRANEOUS_DATA:
    case JWRN_HIT_MARKER:
    case JWRN_MUST_RESYNC:
    case JWRN_HUFF_BAD_CODE:
    case JWRN_NOT_SEQUENTIAL:
    case JWRN_BOGUS_PROGRESSION:
      (*cinfo->err->error_exit)(cinfo);
      break;
    default:
      break;
  }
}

// The error manager of one libjpeg call: errors longjmp to err.jump, warnings are dropped.
jpeg_error_mgr* jpegErrors(JpegError& err) {
  jpeg_error_mgr* m = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpegErrorExit;
  err.mgr.output_message = jpegSilent;
  err.mgr.emit_message = jpegWarningsAreErrors;
  return m;
}

struct JpegContext {
  std::string_view in;
  cv::Mat image;
  int orientation = 1;
  bool cmyk = false;
  int quality = 95;
  unsigned char* out = nullptr;  // encoder output (malloc'ed by jpeg_mem_dest)
  unsigned long out_size = 0;
  std::string error;
  std::string refused;  // memoryProblem
};

// After a longjmp: keeps the message and frees the (de)compressor.
bool jpegFailed(JpegContext* c, const JpegError& err, j_common_ptr cinfo) {
  c->error = err.message;
  jpeg_destroy(cinfo);
  return false;
}

bool jpegDecodeRaw(JpegContext* c) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpegErrors(err);
  if (setjmp(err.jump)) return jpegFailed(c, err, reinterpret_cast<j_common_ptr>(&cinfo));
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, reinterpret_cast<const unsigned char*>(c->in.data()), static_cast<unsigned long>(c->in.size()));
  jpeg_save_markers(&cinfo, JPEG_APP0 + 1, 0xffff);
  jpeg_read_header(&cinfo, TRUE);
  // Before jpeg_start_decompress, which allocates whole-image buffers for progressive files.
  if (!fitsInput(std::uint64_t(cinfo.image_width) * cinfo.image_height * std::uint64_t(cinfo.num_components),
                 c->in.size(), kCodecRatio)) {
    std::snprintf(err.message, sizeof err.message, "image size in the header exceeds what the data can hold");
    std::longjmp(err.jump, 1);
  }
  for (jpeg_saved_marker_ptr m = cinfo.marker_list; m; m = m->next)
    if (m->marker == JPEG_APP0 + 1) {
      const int o = exifOrientation(std::string_view(reinterpret_cast<const char*>(m->data), m->data_length));
      if (o != 1) {
        c->orientation = o;
        break;
      }
    }
  if (cinfo.jpeg_color_space == JCS_GRAYSCALE) {
    cinfo.out_color_space = JCS_GRAYSCALE;
  } else if (cinfo.jpeg_color_space == JCS_CMYK || cinfo.jpeg_color_space == JCS_YCCK) {
    cinfo.out_color_space = JCS_CMYK;
    c->cmyk = true;
  } else {
    cinfo.out_color_space = JCS_RGB;
  }
  jpeg_start_decompress(&cinfo);
  if (std::uint64_t(cinfo.output_width) * cinfo.output_height > kMaxPixels) {
    std::snprintf(err.message, sizeof err.message, "image too large");
    std::longjmp(err.jump, 1);
  }
  {
    // The damaged data of a lying header is caught by jpegWarningsAreErrors; memory here.
    const std::uint64_t px = std::uint64_t(cinfo.output_width) * cinfo.output_height;
    c->refused = memoryProblem(cinfo.output_width, cinfo.output_height, px * cinfo.output_components, px * 3);
    if (!c->refused.empty()) {
      std::snprintf(err.message, sizeof err.message, "%s", c->refused.c_str());
      std::longjmp(err.jump, 1);
    }
  }
  c->image.create(int(cinfo.output_height), int(cinfo.output_width), CV_8UC(cinfo.output_components));
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = c->image.ptr<JSAMPLE>(int(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

bool jpegEncodeRaw(JpegContext* c) {
  jpeg_compress_struct cinfo;
  JpegError err;
  cinfo.err = jpegErrors(err);
  if (setjmp(err.jump)) return jpegFailed(c, err, reinterpret_cast<j_common_ptr>(&cinfo));
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, &c->out, &c->out_size);
  cinfo.image_width = JDIMENSION(c->image.cols);
  cinfo.image_height = JDIMENSION(c->image.rows);
  cinfo.input_components = c->image.channels();
  cinfo.in_color_space = c->image.channels() == 1 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, c->quality, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(c->image.ptr<JSAMPLE>(int(cinfo.next_scanline)));
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  return true;
}

// ---- TIFF -----------------------------------------------------------------------

// libtiff reports through process-wide handlers; the message goes to this thread's slot.
thread_local std::string tiff_error;

void tiffError(const char* module, const char* format, va_list args) {
  char buf[512];
  std::vsnprintf(buf, sizeof buf, format, args);
  tiff_error = module ? std::string(module) + ": " + buf : std::string(buf);
}
void tiffWarning(const char*, const char*, va_list) {}

void installTiffHandlers() {
  static const bool installed = [] {
    TIFFSetErrorHandler(tiffError);
    TIFFSetWarningHandler(tiffWarning);
    return true;
  }();
  (void)installed;
}

// A growable memory file for TIFFClientOpen.
struct MemFile {
  std::string data;
  std::uint64_t pos = 0;
};

tsize_t memRead(thandle_t h, tdata_t buf, tsize_t n) {
  auto* f = static_cast<MemFile*>(h);
  if (f->pos >= f->data.size()) return 0;
  const std::uint64_t k = std::min<std::uint64_t>(std::uint64_t(n), f->data.size() - f->pos);
  std::memcpy(buf, f->data.data() + f->pos, k);
  f->pos += k;
  return tsize_t(k);
}
tsize_t memWrite(thandle_t h, tdata_t buf, tsize_t n) {
  auto* f = static_cast<MemFile*>(h);
  if (f->pos + std::uint64_t(n) > f->data.size()) f->data.resize(f->pos + std::uint64_t(n));
  std::memcpy(f->data.data() + f->pos, buf, std::size_t(n));
  f->pos += std::uint64_t(n);
  return n;
}
toff_t memSeek(thandle_t h, toff_t off, int whence) {
  auto* f = static_cast<MemFile*>(h);
  std::int64_t base = whence == SEEK_CUR ? std::int64_t(f->pos) : whence == SEEK_END ? std::int64_t(f->data.size()) : 0;
  const std::int64_t to = base + std::int64_t(off);
  if (to < 0) return toff_t(-1);
  f->pos = std::uint64_t(to);
  return toff_t(f->pos);
}
int memClose(thandle_t) { return 0; }
toff_t memSize(thandle_t h) { return toff_t(static_cast<MemFile*>(h)->data.size()); }
int memMap(thandle_t, tdata_t*, toff_t*) { return 0; }
void memUnmap(thandle_t, tdata_t, toff_t) {}

TIFF* openMem(MemFile& f, const char* mode) {
  installTiffHandlers();
  tiff_error.clear();
  return TIFFClientOpen("memory", mode, &f, memRead, memWrite, memSeek, memClose, memSize, memMap, memUnmap);
}

std::string tiffMessage(const char* fallback) { return tiff_error.empty() ? fallback : tiff_error; }

// Reads a strip-organized image's scanlines into `img` (whose rows must be one scanline each).
void readScanlines(TIFF* tif, cv::Mat& img, const fs::path& subject) {
  RETEX_CHECK_INPUT(TIFFScanlineSize64(tif) == std::uint64_t(img.step[0]), subject.string(),
                    "corrupt image file: TIFF scanline size");
  for (int y = 0; y < img.rows; ++y)
    if (TIFFReadScanline(tif, img.ptr(y), std::uint32_t(y), 0) < 0)
      throw InvalidInput("corrupt image file: TIFF: " + tiffMessage("read error"), subject.string());
}

}  // namespace

int exifOrientation(std::string_view app1) {
  if (app1.size() < 14 || app1.substr(0, 6) != std::string_view("Exif\0\0", 6)) return 1;
  const std::string_view t = app1.substr(6);  // the TIFF structure
  const bool le = t[0] == 'I' && t[1] == 'I';
  if (!le && !(t[0] == 'M' && t[1] == 'M')) return 1;
  auto u16 = [&](std::size_t at) -> int {
    const auto a = std::uint8_t(t[at]), b = std::uint8_t(t[at + 1]);
    return le ? a | (b << 8) : (a << 8) | b;
  };
  auto u32 = [&](std::size_t at) -> std::uint64_t {
    return le ? std::uint64_t(u16(at)) | (std::uint64_t(u16(at + 2)) << 16)
              : (std::uint64_t(u16(at)) << 16) | std::uint64_t(u16(at + 2));
  };
  const std::uint64_t ifd = u32(4);
  if (ifd + 2 > t.size()) return 1;
  const int entries = u16(std::size_t(ifd));
  for (int i = 0; i < entries; ++i) {
    const std::uint64_t e = ifd + 2 + 12 * std::uint64_t(i);
    if (e + 12 > t.size()) return 1;
    if (u16(std::size_t(e)) == 0x0112 && u16(std::size_t(e) + 2) == 3) {  // Orientation, SHORT
      const int v = u16(std::size_t(e) + 8);
      return v >= 1 && v <= 8 ? v : 1;
    }
  }
  return 1;
}

cv::Mat orient(const cv::Mat& image, int orientation) {
  cv::Mat out;
  switch (orientation) {
    case 2: cv::flip(image, out, 1); break;
    case 3: cv::rotate(image, out, cv::ROTATE_180); break;
    case 4: cv::flip(image, out, 0); break;
    case 5: cv::transpose(image, out); break;
    case 6: cv::rotate(image, out, cv::ROTATE_90_CLOCKWISE); break;
    case 7:
      cv::transpose(image, out);
      cv::rotate(out, out, cv::ROTATE_180);
      break;
    case 8: cv::rotate(image, out, cv::ROTATE_90_COUNTERCLOCKWISE); break;
    default: out = image;
  }
  return out;
}

cv::Mat decodePng(std::string_view bytes, const fs::path& subject) {
  PngContext c;
  c.in = bytes;
  if (!pngDecodeRaw(&c)) {
    if (!c.refused.empty()) throw OutOfMemory(c.refused, subject.string());
    throw InvalidInput("corrupt image file: PNG: " + (c.error.empty() ? std::string("out of memory") : c.error),
                       subject.string());
  }
  return c.image;
}

cv::Mat decodeJpeg(std::string_view bytes, const fs::path& subject) {
  JpegContext c;
  c.in = bytes;
  if (!jpegDecodeRaw(&c)) {
    if (!c.refused.empty()) throw OutOfMemory(c.refused, subject.string());
    throw InvalidInput("corrupt image file: JPEG: " + c.error, subject.string());
  }
  if (c.cmyk) {
    // Adobe CMYK (stored inverted, as Photoshop writes it): R ~ C K / 255, in OpenCV's
    // integer form (K - ((255 - C) K >> 8)) so both decoders give the same values.
    cv::Mat rgb(c.image.size(), CV_8UC3);
    for (int y = 0; y < rgb.rows; ++y) {
      const uchar* s = c.image.ptr<uchar>(y);
      uchar* d = rgb.ptr<uchar>(y);
      for (int x = 0; x < rgb.cols; ++x, s += 4, d += 3)
        for (int k = 0; k < 3; ++k) d[k] = uchar(s[3] - (((255 - s[k]) * s[3]) >> 8));
    }
    c.image = rgb;
  }
  return orient(c.image, c.orientation);
}

cv::Mat decodeTiff(std::string_view bytes, const fs::path& subject) {
  MemFile f{std::string(bytes), 0};
  TIFF* tif = openMem(f, "rm");
  if (!tif) throw InvalidInput("corrupt image file: TIFF: " + tiffMessage("cannot open"), subject.string());
  struct Closer {
    TIFF* t;
    ~Closer() { TIFFClose(t); }
  } closer{tif};
  std::uint32_t w = 0, h = 0;
  std::uint16_t spp = 1, bps = 8, format = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG, photometric = 0;
  TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w);
  TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h);
  TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bps);
  TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
  TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &planar);
  TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric);
  RETEX_CHECK_INPUT(w > 0 && h > 0, subject.string(), "corrupt image file: TIFF without a size");
  RETEX_CHECK_INPUT(std::uint64_t(w) * h <= kMaxPixels, subject.string(), "TIFF image {}x{} is too large", w, h);
  std::uint16_t compression = COMPRESSION_NONE;
  TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
  const std::uint64_t ratio = compression == COMPRESSION_NONE       ? 1
                              : compression == COMPRESSION_PACKBITS ? kPackBitsRatio
                              : compression == COMPRESSION_ADOBE_DEFLATE || compression == COMPRESSION_DEFLATE
                                  ? kDeflateRatio
                                  : kCodecRatio;
  RETEX_CHECK_INPUT(fitsInput((std::uint64_t(w) * h * spp * bps + 7) / 8, bytes.size(), ratio), subject.string(),
                    "corrupt image file: TIFF {}x{}x{} at {} bits exceeds what {} bytes can hold", w, h, spp, bps,
                    bytes.size());
  {
    const std::string problem =
        memoryProblem(w, h, std::uint64_t(w) * h * std::max<std::uint64_t>(spp, 4) * 4, std::uint64_t(w) * h * 4);
    if (!problem.empty()) throw OutOfMemory(problem, subject.string());
  }
  if (photometric == PHOTOMETRIC_LOGLUV && spp == 3) {
    // SGI LogLuv (what OpenCV writes for 3-channel float): libtiff decodes it to CIE XYZ floats.
    TIFFSetField(tif, TIFFTAG_SGILOGDATAFMT, SGILOGDATAFMT_FLOAT);
    cv::Mat xyz(int(h), int(w), CV_32FC3);
    readScanlines(tif, xyz, subject);
    cv::Mat rgb;
    cv::cvtColor(xyz, rgb, cv::COLOR_XYZ2RGB);
    return rgb;
  }
  const bool plain = planar == PLANARCONFIG_CONTIG && spp >= 1 && spp <= 4 &&
                     (photometric == PHOTOMETRIC_MINISBLACK || photometric == PHOTOMETRIC_MINISWHITE ||
                      photometric == PHOTOMETRIC_RGB) &&
                     ((format == SAMPLEFORMAT_UINT && (bps == 8 || bps == 16)) ||
                      (format == SAMPLEFORMAT_IEEEFP && bps == 32));
  if (plain) {
    const int depth = bps == 8 ? CV_8U : bps == 16 ? CV_16U : CV_32F;
    cv::Mat img(int(h), int(w), CV_MAKETYPE(depth, spp));
    if (TIFFIsTiled(tif)) {
      // Tiles: each decoded into a tile buffer and copied into place (edge tiles clipped).
      std::uint32_t tw = 0, th = 0;
      TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw);
      TIFFGetField(tif, TIFFTAG_TILELENGTH, &th);
      RETEX_CHECK_INPUT(tw > 0 && th > 0 && std::uint64_t(tw) * th <= kMaxPixels &&
                            TIFFTileSize64(tif) == std::uint64_t(tw) * th * img.elemSize() &&
                            fitsInput(TIFFTileSize64(tif), bytes.size(), ratio),
                        subject.string(), "corrupt image file: TIFF tile size");
      cv::Mat tile(int(th), int(tw), img.type());
      for (std::uint32_t ty = 0; ty < h; ty += th)
        for (std::uint32_t tx = 0; tx < w; tx += tw) {
          if (TIFFReadTile(tif, tile.data, tx, ty, 0, 0) < 0)
            throw InvalidInput("corrupt image file: TIFF: " + tiffMessage("read error"), subject.string());
          const cv::Rect r(int(tx), int(ty), int(std::min(tw, w - tx)), int(std::min(th, h - ty)));
          tile(cv::Rect(0, 0, r.width, r.height)).copyTo(img(r));
        }
    } else {
      readScanlines(tif, img, subject);
    }
    if (photometric == PHOTOMETRIC_MINISWHITE && depth != CV_32F) {
      cv::Mat inverted;
      cv::bitwise_not(img, inverted);
      img = inverted;
    }
    return img;
  }
  // Anything else (palette, YCbCr, bilevel, separate planes, ...): libtiff's RGBA reader (8-bit).
  cv::Mat abgr(int(h), int(w), CV_8UC4);
  if (!TIFFReadRGBAImageOriented(tif, w, h, abgr.ptr<std::uint32_t>(), ORIENTATION_TOPLEFT, 0))
    throw InvalidInput("corrupt or unsupported image file: TIFF: " + tiffMessage("cannot decode"), subject.string());
  // Each pixel is a uint32 ABGR (R in the low byte): in memory on a little-endian host R, G, B, A.
  cv::Mat rgba = abgr;
  if (!littleEndianHost()) {
    rgba.create(abgr.size(), CV_8UC4);
    for (int y = 0; y < int(h); ++y)
      for (int x = 0; x < int(w); ++x) {
        const std::uint32_t p = abgr.at<std::uint32_t>(y, x);
        rgba.at<cv::Vec4b>(y, x) = {uchar(p), uchar(p >> 8), uchar(p >> 16), uchar(p >> 24)};
      }
  }
  std::uint16_t extra = 0, *extra_types = nullptr;
  const bool alpha = TIFFGetField(tif, TIFFTAG_EXTRASAMPLES, &extra, &extra_types) && extra > 0;
  if (alpha) return rgba;
  cv::Mat rgb;
  cv::cvtColor(rgba, rgb, cv::COLOR_RGBA2RGB);
  return rgb;
}

std::string encodePng(const cv::Mat& image, int compression, const fs::path& subject) {
  PngContext c;
  c.image = image.isContinuous() ? image : image.clone();
  c.compression = compression;
  if (!pngEncodeRaw(&c)) throw Error("PNG encoder failed: " + c.error, subject.string());
  return std::move(c.out);
}

std::string encodeJpeg(const cv::Mat& image, int quality, const fs::path& subject) {
  JpegContext c;
  c.image = image;
  c.quality = quality;
  const bool ok = jpegEncodeRaw(&c);
  std::string out = ok && c.out ? std::string(reinterpret_cast<const char*>(c.out), c.out_size) : std::string();
  std::free(c.out);
  if (!ok) throw Error("JPEG encoder failed: " + c.error, subject.string());
  return out;
}

std::string encodeTiff(const cv::Mat& image, const fs::path& subject) {
  MemFile f;
  TIFF* tif = openMem(f, "w");
  if (!tif) throw Error("TIFF encoder failed: " + tiffMessage("cannot open"), subject.string());
  const int n = image.channels();
  const std::uint16_t bps = image.depth() == CV_16U ? 16 : 8;
  bool ok = TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, std::uint32_t(image.cols)) &&
            TIFFSetField(tif, TIFFTAG_IMAGELENGTH, std::uint32_t(image.rows)) &&
            TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, std::uint16_t(n)) &&
            TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, bps) &&
            TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, std::uint16_t(SAMPLEFORMAT_UINT)) &&
            TIFFSetField(tif, TIFFTAG_PLANARCONFIG, std::uint16_t(PLANARCONFIG_CONTIG)) &&
            TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, std::uint16_t(n == 1 ? PHOTOMETRIC_MINISBLACK : PHOTOMETRIC_RGB)) &&
            TIFFSetField(tif, TIFFTAG_COMPRESSION, std::uint16_t(COMPRESSION_LZW)) &&
            TIFFSetField(tif, TIFFTAG_PREDICTOR, std::uint16_t(PREDICTOR_HORIZONTAL)) &&
            TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tif, 0));
  if (ok && n == 4) {
    const std::uint16_t extra[1] = {EXTRASAMPLE_UNASSALPHA};
    ok = TIFFSetField(tif, TIFFTAG_EXTRASAMPLES, std::uint16_t(1), extra);
  }
  for (int y = 0; ok && y < image.rows; ++y)
    ok = TIFFWriteScanline(tif, const_cast<uchar*>(image.ptr(y)), std::uint32_t(y), 0) >= 0;
  ok = ok && TIFFWriteDirectory(tif);
  TIFFClose(tif);
  if (!ok) throw Error("TIFF encoder failed: " + tiffMessage("write error"), subject.string());
  return std::move(f.data);
}

}  // namespace retex::io::detail
