// Video I/O: frame folders here; video files through the FFmpeg module (video_ffmpeg.cpp,
// loaded with dlopen on first use: see video_plugin.h and video.h).
#include "io/video.h"

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "io/codecs.h"
#include "io/io_util.h"
#include "io/video_plugin.h"

namespace retex::io {

namespace fs = std::filesystem;

void VideoReadOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(folder_fps) && folder_fps > 0, "folder_fps", "folder_fps must be > 0, got {}", folder_fps);
}

void VideoWriteOptions::check() const {
  RETEX_CHECK_ARG(std::isfinite(fps) && fps > 0 && fps <= 1000, "fps", "fps must be in (0, 1000], got {}", fps);
  RETEX_CHECK_ARG(crf >= 0 && crf <= 51, "crf", "crf must be in 0..51, got {}", crf);
  static const char* const kPresets[] = {"ultrafast", "superfast", "veryfast", "faster", "fast",
                                         "medium",    "slow",      "slower",   "veryslow"};
  RETEX_CHECK_ARG(std::find(std::begin(kPresets), std::end(kPresets), preset) != std::end(kPresets), "preset",
                  "preset must be one of ultrafast superfast veryfast faster fast medium slow slower veryslow, got '{}'",
                  sanitized(preset));
  RETEX_CHECK_ARG(png_compression >= 0 && png_compression <= 9, "png_compression",
                  "png_compression must be in 0..9, got {}", png_compression);
}

bool isVideoExtension(const fs::path& path) {
  static const char* const kExt[] = {".mp4", ".m4v", ".mov", ".mkv", ".webm", ".avi", ".mpg",
                                     ".mpeg", ".ts", ".mts", ".flv", ".wmv", ".ogv", ".3gp", ".y4m"};
  const std::string ext = detail::lowerExtension(path);
  return std::find(std::begin(kExt), std::end(kExt), ext) != std::end(kExt);
}

namespace {

// ---------------------------------------------------------------------------------------
// The FFmpeg module.

constexpr const char* kModuleName = "retex_video_ffmpeg.so";

fs::path executableDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

const retex_video_api* loadModule(std::string& error) {
  std::vector<fs::path> candidates;
  const char* env = std::getenv("RETEX_VIDEO_MODULE");
  if (env && *env) {
    candidates.emplace_back(env);
  } else {
    const fs::path dir = executableDir();
    if (!dir.empty()) {
      candidates.push_back(dir / kModuleName);
      candidates.push_back(dir / ".." / "lib" / "retex" / kModuleName);
    }
#ifdef RETEX_VIDEO_MODULE_BUILD_PATH
    candidates.emplace_back(RETEX_VIDEO_MODULE_BUILD_PATH);
#endif
  }
  std::string looked;
  for (const fs::path& p : candidates) {
    std::error_code ec;
    looked += fmt::format("{}{}", looked.empty() ? "" : ", ", p.string());
    if (!fs::exists(p, ec)) continue;
    void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      error = fmt::format("cannot load the video module {}: {}", p.string(), why ? why : "dlopen failed");
      return nullptr;
    }
    auto fn = reinterpret_cast<retex_video_api_fn>(dlsym(handle, RETEX_VIDEO_API_SYMBOL));
    const retex_video_api* api = fn ? fn() : nullptr;
    if (!api || api->abi_version != RETEX_VIDEO_ABI_VERSION) {
      error = fmt::format("the video module {} is not this build's (ABI {} expected); rebuild retex_video_ffmpeg",
                          p.string(), RETEX_VIDEO_ABI_VERSION);
      return nullptr;
    }
    return api;
  }
  error = fmt::format(
      "the video module {} was not found (looked at: {}); build the retex_video_ffmpeg target, put it next to the "
      "retex executable or set RETEX_VIDEO_MODULE to its path",
      kModuleName, looked);
  return nullptr;
}

// The module, loaded once per process; throws retex::Error (exit 1) when it cannot be.
const retex_video_api& videoApi() {
  static std::once_flag once;
  static const retex_video_api* api = nullptr;
  static std::string error;
  std::call_once(once, [] { api = loadModule(error); });
  if (!api) throw Error(error);
  return *api;
}

[[noreturn]] void throwStatus(const retex_video_status& st, const std::string& subject) {
  if (st.code == 2) throw InvalidInput(st.message, subject);
  throw Error(st.message[0] ? st.message : "video module failure", subject);
}

void checkSeek(int frame, const VideoInfo& info, const std::string& subject) {
  if (frame < 0 || frame >= info.frame_count)
    throw InvalidArgument(fmt::format("seek: frame {} is out of range (0..{})", frame, info.frame_count - 1), subject);
}

class FfmpegSource final : public FrameSource {
 public:
  FfmpegSource(const retex_video_api& api, retex_video_reader* r, std::string subject)
      : api_(api), r_(r), subject_(std::move(subject)) {
    retex_video_stream_info si{};
    api_.reader_info(r_, &si);
    info_.width = si.width;
    info_.height = si.height;
    info_.frame_count = si.frame_count;
    info_.fps = si.fps;
    info_.format = si.format;
    info_.codec = si.codec;
    info_.pix_fmt = si.pix_fmt;
    info_.duration_s = si.duration_s;
  }
  ~FfmpegSource() override { api_.close_reader(r_); }
  const VideoInfo& info() const override { return info_; }
  bool read(cv::Mat& bgr8) override {
    if (failed_) throw InvalidInput("the video cannot be read past an earlier error", subject_);
    bgr8.create(info_.height, info_.width, CV_8UC3);
    retex_video_status st{};
    const int got = api_.read_frame(r_, bgr8.data, bgr8.step[0], &st);
    if (got < 0) {
      failed_ = true;
      throwStatus(st, subject_);
    }
    return got == 1;
  }
  void seek(int frame) override {
    checkSeek(frame, info_, subject_);
    retex_video_status st{};
    if (api_.seek(r_, frame, &st) < 0) {
      failed_ = true;
      throwStatus(st, subject_);
    }
    failed_ = false;
  }

 private:
  const retex_video_api& api_;
  retex_video_reader* r_;
  std::string subject_;
  VideoInfo info_;
  bool failed_ = false;
};

std::unique_ptr<FrameSource> openFfmpeg(const char* path, std::string_view bytes, const std::string& subject) {
  const retex_video_api& api = videoApi();
  retex_video_status st{};
  retex_video_reader* r = api.open_reader(path, bytes.data(), bytes.size(), &st);
  if (!r) throwStatus(st, subject);
  return std::make_unique<FfmpegSource>(api, r, subject);
}

// ---------------------------------------------------------------------------------------
// Frame folders.

struct FrameFile {
  fs::path path;
  std::string number;  // the last run of digits in the name, leading zeros removed
};

// Width and height from a PNG's IHDR or a JPEG's SOF segment (EXIF orientation applied),
// without decoding; InvalidInput naming the file when it is neither.
struct FrameHeader {
  int width = 0, height = 0;
  std::string codec, pix_fmt;
};

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

FrameHeader readFrameHeader(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  RETEX_CHECK_INPUT(in, path.string(), "cannot open the frame file");
  unsigned char head[33] = {0};
  in.read(reinterpret_cast<char*>(head), sizeof head);
  const std::streamsize got = in.gcount();
  RETEX_CHECK_INPUT(got > 0, path.string(), "frame file is empty");
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  FrameHeader h;
  if (got >= 8 && std::equal(kPng, kPng + 8, head)) {
    RETEX_CHECK_INPUT(got == 33 && std::equal(head + 12, head + 16, "IHDR"), path.string(), "corrupt PNG frame: no IHDR");
    const std::uint32_t w = be32(head + 16), h32 = be32(head + 20);
    RETEX_CHECK_INPUT(w > 0 && h32 > 0 && w <= 1u << 16 && h32 <= 1u << 16, path.string(), "corrupt PNG frame: size {}x{}",
                      w, h32);
    h.width = int(w);
    h.height = int(h32);
    h.codec = "png";
    const int depth = head[24], type = head[25];
    static const char* const kTypes[] = {"gray", "?", "rgb24", "pal8", "ya8", "?", "rgba"};
    h.pix_fmt = type <= 6 ? kTypes[type] : "?";
    if (depth == 16) h.pix_fmt = type == 0 ? "gray16" : type == 2 ? "rgb48" : type == 6 ? "rgba64" : "ya16";
    return h;
  }
  RETEX_CHECK_INPUT(got >= 4 && head[0] == 0xFF && head[1] == 0xD8, path.string(),
                    "not a PNG or JPEG frame (by its first bytes)");
  // JPEG: walk the marker segments to the first SOFn.
  in.clear();
  in.seekg(2);
  int orientation = 1;
  for (int segments = 0; segments < 4096; ++segments) {
    unsigned char m[4];
    in.read(reinterpret_cast<char*>(m), 2);
    RETEX_CHECK_INPUT(in.gcount() == 2 && m[0] == 0xFF, path.string(), "corrupt JPEG frame: no frame header");
    while (m[1] == 0xFF) {  // fill bytes
      in.read(reinterpret_cast<char*>(m + 1), 1);
      RETEX_CHECK_INPUT(in.gcount() == 1, path.string(), "corrupt JPEG frame: no frame header");
    }
    const int marker = m[1];
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) continue;
    RETEX_CHECK_INPUT(marker != 0xD9 && marker != 0xDA, path.string(), "corrupt JPEG frame: no frame header");
    in.read(reinterpret_cast<char*>(m + 2), 2);
    RETEX_CHECK_INPUT(in.gcount() == 2, path.string(), "corrupt JPEG frame: cut short");
    const int len = (m[2] << 8) | m[3];
    RETEX_CHECK_INPUT(len >= 2, path.string(), "corrupt JPEG frame: segment length {}", len);
    std::string seg(size_t(len - 2), '\0');
    in.read(seg.data(), len - 2);
    RETEX_CHECK_INPUT(in.gcount() == len - 2, path.string(), "corrupt JPEG frame: cut short");
    if (marker == 0xE1 && seg.size() > 6 && seg.compare(0, 6, std::string("Exif\0\0", 6)) == 0)
      orientation = detail::exifOrientation(seg);
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (!sof) continue;
    RETEX_CHECK_INPUT(seg.size() >= 6, path.string(), "corrupt JPEG frame: short frame header");
    const auto* s = reinterpret_cast<const unsigned char*>(seg.data());
    int w = (s[3] << 8) | s[4], hh = (s[1] << 8) | s[2];
    RETEX_CHECK_INPUT(w > 0 && hh > 0, path.string(), "corrupt JPEG frame: size {}x{}", w, hh);
    if (orientation >= 5 && orientation <= 8) std::swap(w, hh);
    h.width = w;
    h.height = hh;
    h.codec = "jpeg";
    h.pix_fmt = s[5] == 1 ? "gray" : s[5] == 4 ? "cmyk" : "yuvj";
    return h;
  }
  throw InvalidInput("corrupt JPEG frame: no frame header", path.string());
}

// Decoded frame (any layout codecs.h gives) -> CV_8UC3 BGR.
cv::Mat toBgr8(const cv::Mat& decoded) {
  cv::Mat m8;
  if (decoded.depth() == CV_16U)
    decoded.convertTo(m8, CV_8U, 1.0 / 257.0);
  else
    m8 = decoded;
  cv::Mat bgr;
  switch (m8.channels()) {
    case 1: cv::cvtColor(m8, bgr, cv::COLOR_GRAY2BGR); break;
    case 2: {
      cv::Mat grey;
      cv::extractChannel(m8, grey, 0);
      cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
      break;
    }
    case 3: cv::cvtColor(m8, bgr, cv::COLOR_RGB2BGR); break;
    default: cv::cvtColor(m8, bgr, cv::COLOR_RGBA2BGR); break;
  }
  return bgr;
}

class FolderSource final : public FrameSource {
 public:
  FolderSource(const fs::path& dir, const VideoReadOptions& options) : dir_(dir) {
    const std::string subject = dir.string();
    std::error_code ec;
    fs::directory_iterator it(dir, ec), end;
    RETEX_CHECK_INPUT(!ec, subject, "cannot list the frame folder: {}", ec.message());
    for (; it != end; it.increment(ec)) {
      RETEX_CHECK_INPUT(!ec, subject, "cannot list the frame folder: {}", ec.message());
      const fs::path p = it->path();
      const std::string ext = detail::lowerExtension(p);
      if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") continue;  // other files (notes, camera data) are not frames
      const std::string stem = p.stem().string();
      const size_t last = stem.find_last_of("0123456789");
      RETEX_CHECK_INPUT(last != std::string::npos, p.string(), "frame file name has no frame number");
      size_t first = last;
      while (first > 0 && std::isdigit(static_cast<unsigned char>(stem[first - 1]))) --first;
      std::string number = stem.substr(first, last + 1 - first);
      number.erase(0, std::min(number.find_first_not_of('0'), number.size() - 1));
      frames_.push_back({p, number});
    }
    RETEX_CHECK_INPUT(!frames_.empty(), subject, "a directory with no frames (no files .png / .jpg / .jpeg with a number in the name)");
    std::sort(frames_.begin(), frames_.end(), [](const FrameFile& a, const FrameFile& b) {
      if (a.number.size() != b.number.size()) return a.number.size() < b.number.size();
      if (a.number != b.number) return a.number < b.number;
      return a.path < b.path;
    });
    for (size_t i = 1; i < frames_.size(); ++i)
      RETEX_CHECK_INPUT(frames_[i].number != frames_[i - 1].number, frames_[i].path.string(),
                        "two frames have number {}: {} and {}", frames_[i].number,
                        frames_[i - 1].path.filename().string(), frames_[i].path.filename().string());
    RETEX_CHECK_INPUT(frames_.size() <= size_t(1) << 30, subject, "too many frames ({})", frames_.size());
    const FrameHeader first = readFrameHeader(frames_[0].path);
    bool mixed = false;
    for (size_t i = 1; i < frames_.size(); ++i) {
      const FrameHeader h = readFrameHeader(frames_[i].path);
      RETEX_CHECK_INPUT(h.width == first.width && h.height == first.height, frames_[i].path.string(),
                        "frame is {}x{}; the first frame ({}) is {}x{}", h.width, h.height,
                        frames_[0].path.filename().string(), first.width, first.height);
      mixed = mixed || h.codec != first.codec;
    }
    info_.width = first.width;
    info_.height = first.height;
    info_.frame_count = static_cast<int>(frames_.size());
    info_.fps = options.folder_fps;
    info_.format = "frames";
    info_.codec = mixed ? "png+jpeg" : first.codec;
    info_.pix_fmt = first.pix_fmt;
    info_.duration_s = info_.frame_count / info_.fps;
  }
  const VideoInfo& info() const override { return info_; }
  bool read(cv::Mat& bgr8) override {
    if (next_ >= frames_.size()) return false;
    const fs::path& p = frames_[next_].path;
    const std::string bytes = detail::readInputFile(p);
    const cv::Mat decoded = detail::lowerExtension(p) == ".png" ? detail::decodePng(bytes, p) : detail::decodeJpeg(bytes, p);
    RETEX_CHECK_INPUT(decoded.cols == info_.width && decoded.rows == info_.height, p.string(),
                      "frame decodes to {}x{}; the folder's frames are {}x{}", decoded.cols, decoded.rows, info_.width,
                      info_.height);
    bgr8 = toBgr8(decoded);
    ++next_;
    return true;
  }
  void seek(int frame) override {
    checkSeek(frame, info_, dir_.string());
    next_ = static_cast<size_t>(frame);
  }

 private:
  fs::path dir_;
  std::vector<FrameFile> frames_;
  VideoInfo info_;
  size_t next_ = 0;
};

// ---------------------------------------------------------------------------------------
// Sinks.

// The frame as contiguous CV_8UC3 BGR; InvalidArgument for a wrong size or type.
cv::Mat checkedFrame(const cv::Mat& frame, cv::Size size, const std::string& subject) {
  RETEX_CHECK_ARG(frame.depth() == CV_8U && (frame.channels() == 3 || frame.channels() == 1), subject,
                  "frames must be 8-bit BGR (CV_8UC3) or grey (CV_8UC1), got type {}", frame.type());
  RETEX_CHECK_ARG(frame.size() == size, subject, "frame is {}x{}; the output was opened for {}x{}", frame.cols,
                  frame.rows, size.width, size.height);
  cv::Mat bgr;
  if (frame.channels() == 1)
    cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
  else
    bgr = frame.isContinuous() ? frame : frame.clone();
  return bgr;
}

class Mp4Sink final : public FrameSink {
 public:
  Mp4Sink(const fs::path& path, cv::Size size, const VideoWriteOptions& options)
      : api_(videoApi()), file_(path), size_(size), subject_(path.string()) {
    retex_video_write_params p{};
    p.width = size.width;
    p.height = size.height;
    p.fps = options.fps;
    p.crf = options.crf;
    p.preset = options.preset.c_str();
    p.format = "mp4";
    retex_video_status st{};
    w_ = api_.open_writer(file_.tempPath().c_str(), &p, &st);
    if (!w_) throwStatus(st, subject_);
  }
  ~Mp4Sink() override {
    if (w_) api_.close_writer(w_);  // the AtomicFile then removes the unfinished temporary
  }
  void write(const cv::Mat& bgr8) override {
    RETEX_CHECK(w_, "write after close ({})", subject_);
    const cv::Mat frame = checkedFrame(bgr8, size_, subject_);
    retex_video_status st{};
    if (api_.write_frame(w_, frame.data, frame.step[0], &st) < 0) throwStatus(st, subject_);
    ++frames_;
  }
  void close() override {
    RETEX_CHECK(w_, "close called twice ({})", subject_);
    RETEX_CHECK_ARG(frames_ > 0, subject_, "no frames were written");
    retex_video_status st{};
    const int ok = api_.finish_writer(w_, &st);
    api_.close_writer(w_);
    w_ = nullptr;
    if (ok < 0) throwStatus(st, subject_);
    file_.commit();
  }

 private:
  const retex_video_api& api_;
  AtomicFile file_;
  cv::Size size_;
  std::string subject_;
  retex_video_writer* w_ = nullptr;
  int frames_ = 0;
};

class FolderSink final : public FrameSink {
 public:
  FolderSink(const fs::path& dir, cv::Size size, const VideoWriteOptions& options)
      : staged_(dir, dir.string(), "frame_000000.png", /*clean=*/true),
        size_(size),
        compression_(options.png_compression),
        subject_(dir.string()) {
    staged_.create();
  }
  void write(const cv::Mat& bgr8) override {
    RETEX_CHECK(!closed_, "write after close ({})", subject_);
    const cv::Mat frame = checkedFrame(bgr8, size_, subject_);
    cv::Mat rgb;
    cv::cvtColor(frame, rgb, cv::COLOR_BGR2RGB);
    const fs::path file = staged_.create() / fmt::format("frame_{:06d}.png", frames_);
    const std::string bytes = detail::encodePng(rgb, compression_, file);
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    RETEX_CHECK(out, "cannot write {}", file.string());
    ++frames_;
  }
  void close() override {
    RETEX_CHECK(!closed_, "close called twice ({})", subject_);
    RETEX_CHECK_ARG(frames_ > 0, subject_, "no frames were written");
    closed_ = true;
    staged_.commit();
  }

 private:
  StagedDir staged_;
  cv::Size size_;
  int compression_;
  std::string subject_;
  int frames_ = 0;
  bool closed_ = false;
};

}  // namespace

std::unique_ptr<FrameSource> openFrameSource(const fs::path& path, const VideoReadOptions& options) {
  options.check();
  const std::string subject = path.string();
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  RETEX_CHECK_INPUT(fs::exists(status), subject, "does not exist");
  if (fs::is_directory(status)) return std::make_unique<FolderSource>(path, options);
  RETEX_CHECK_INPUT(fs::is_regular_file(status), subject, "not a regular file");
  RETEX_CHECK_INPUT(fs::file_size(path, ec) > 0 || ec, subject, "file is empty");
  return openFfmpeg(path.c_str(), {}, subject);
}

std::unique_ptr<FrameSource> openVideoMemory(std::string_view bytes, const std::string& subject) {
  RETEX_CHECK_INPUT(!bytes.empty(), subject, "file is empty");
  return openFfmpeg(nullptr, bytes, subject);
}

std::unique_ptr<FrameSink> openFrameSink(const fs::path& path, cv::Size size, const VideoWriteOptions& options) {
  options.check();
  const std::string subject = path.string();
  RETEX_CHECK_ARG(size.width > 0 && size.height > 0, subject, "frame size must be positive, got {}x{}", size.width,
                  size.height);
  const std::string ext = detail::lowerExtension(path);
  if (ext == ".mp4") {
    RETEX_CHECK_ARG(size.width % 2 == 0 && size.height % 2 == 0, subject,
                    "an .mp4 (H.264 yuv420p) needs an even frame size, got {}x{}", size.width, size.height);
    std::error_code ec;
    RETEX_CHECK_INPUT(!fs::is_directory(path, ec), subject, "'{}' is a folder", subject);
    return std::make_unique<Mp4Sink>(path, size, options);
  }
  RETEX_CHECK_INPUT(!isVideoExtension(path), subject,
                    "only .mp4 videos are written (or a frame folder: a path without a video extension)");
  return std::make_unique<FolderSink>(path, size, options);
}

std::string videoModuleVersions() { return videoApi().ffmpeg_versions(); }

}  // namespace retex::io
