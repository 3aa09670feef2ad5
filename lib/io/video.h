#pragma once
// Video files and folders of numbered frames <-> 8-bit BGR frames (cv::Mat CV_8UC3).
//
// Video files (MP4, MOV, MKV/WebM, AVI, MPEG-TS, FLV, ...: what FFmpeg's libavformat
// demuxes, decoded by libavcodec) go through the FFmpeg module `retex_video_ffmpeg.so`, which
// lib/io loads with dlopen on the first video file, so that processes which never touch a
// video do not load FFmpeg's ~134 shared libraries (docs/video.md "Video I/O"). It is looked
// for at $RETEX_VIDEO_MODULE (when set: only there), next to the executable, in
// ../lib/retex/ beside it, and at the path the build wrote it to. Frame folders need no module.
//
// Frames are 8-bit BGR (OpenCV's order, as cv::VideoCapture gives them; not the float RGB
// of io/image.h), grey input expanded to three channels, alpha dropped, 16-bit PNGs scaled.
// Bad input throws retex::InvalidInput naming the file (exit 2); a missing module, an
// encoder failure or a failed write throw retex::Error (exit 1).
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

namespace retex::io {

struct VideoReadOptions {
  double folder_fps = 25;  // frame rate reported for a folder of frames (frames have none), > 0
  void check() const;      // throws InvalidArgument naming the field
};

struct VideoWriteOptions {
  double fps = 25;                 // frame rate of an .mp4 (a frame folder stores none), > 0 and <= 1000
  int crf = 18;                    // x264 constant rate factor, 0 (lossless luma) .. 51; 18 is visually lossless
  std::string preset = "medium";   // x264 speed / size trade-off: ultrafast .. veryslow
  int png_compression = 3;         // frame folders: PNG zlib level 0 .. 9
  void check() const;              // throws InvalidArgument naming the field
};

struct VideoInfo {
  int width = 0, height = 0;   // frame size in pixels
  int frame_count = 0;         // number of frames (counted exactly if the container doesn't say)
  double fps = 0;              // frames per second (frame folders: VideoReadOptions::folder_fps)
  std::string format;          // "mp4", "avi", "frames", ...
  std::string codec;           // "h264", "cinepak", "png", ...
  std::string pix_fmt;         // the stream's pixel format ("yuv420p"); frame folders: "bgr24" / "gray" of the first frame
  double duration_s = 0;       // container duration in seconds (frame folders: frame_count / fps)
};

class FrameSource {            // frames in order, 8-bit BGR (3 channels, like the rest of io), grey input expanded
 public:
  virtual ~FrameSource() = default;
  virtual const VideoInfo& info() const = 0;
  virtual bool read(cv::Mat& bgr8) = 0;           // next frame; false at the end
  virtual void seek(int frame) = 0;               // next read() returns this frame; out of range -> InvalidArgument
};

// A video file (mp4/mov/mkv/avi/... anything FFmpeg demuxes) or a folder of numbered frames
// (PNG/JPEG, sorted by the number in the name, all the same size). Bad input -> retex InvalidInput-style error (exit 2) naming the file.
//
// Video files: the stream is demuxed once at open (frame count and key frames; a container
// that declares more frames than it holds is "truncated"), then decoded as read() asks;
// seek() decodes from the key frame before the target. Corrupt data is an error, never
// concealed. Folders: every .png/.jpg/.jpeg entry is a frame, numbered by the last run of
// digits in its name (gaps allowed, two frames with one number refused); other files (a
// licence, camera data) are ignored; every frame's header is read at open (sizes must agree).
std::unique_ptr<FrameSource> openFrameSource(const std::filesystem::path& path, const VideoReadOptions& = {});

// The same for a video file's bytes in memory (the fuzz target; `subject` names them in
// errors). `bytes` must outlive the source.
std::unique_ptr<FrameSource> openVideoMemory(std::string_view bytes, const std::string& subject);

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void write(const cv::Mat& bgr8) = 0;  // must match the size given at open
  virtual void close() = 0;                      // finishes and moves into place (temp file/dir + rename); destructor without close() discards
};

// ".mp4" -> H.264, yuv420p, plays in a browser (faststart); otherwise a directory of frame_000000.png ...
// MP4: the size must be even (4:2:0 chroma), frames tagged BT.709 limited range; an existing
// file is replaced on close(). Folder: the path must be absent, empty or a previous frame
// folder (holding frame_000000.png), which close() replaces whole. write() takes CV_8UC3 BGR
// (CV_8UC1 grey is expanded); a wrong size or type is InvalidArgument.
std::unique_ptr<FrameSink> openFrameSink(const std::filesystem::path& path, cv::Size size, const VideoWriteOptions& = {});

// True when `path` names something openFrameSource would take as a video file by its
// extension (.mp4 .m4v .mov .mkv .webm .avi .mpg .mpeg .ts .mts .flv .wmv .ogv .3gp .y4m).
bool isVideoExtension(const std::filesystem::path& path);

// FFmpeg's library versions ("libavformat 59.27.100, ..."), loading the module; throws
// retex::Error when it cannot be loaded.
std::string videoModuleVersions();

}  // namespace retex::io
