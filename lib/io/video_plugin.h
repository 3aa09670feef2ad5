#pragma once
// Internal to lib/io: the C ABI between lib/io/video.cpp and the FFmpeg video module
// (lib/io/video_ffmpeg.cpp, built as the shared MODULE `retex_video_ffmpeg`). FFmpeg's
// libraries pull ~134 shared libraries into a process; the retex binary does not link them:
// lib/io dlopen()s the module the first time a video file is opened (video.cpp says where it
// looks). Plain C types only, so the module and its loader share no C++ runtime state.
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Bumped whenever a struct or function below changes; the loader refuses another version.
#define RETEX_VIDEO_ABI_VERSION 1

// Result of every call that can fail: code 0 ok, 2 bad input (corrupt / unsupported file),
// 1 runtime failure (out of memory, encoder missing, I/O error on output). `message` is
// NUL-terminated, without the file name (the caller adds it).
typedef struct retex_video_status {
  int code;
  char message[512];
} retex_video_status;

typedef struct retex_video_stream_info {
  int width, height;      // frame size in pixels
  int frame_count;        // frames present (packets of the video stream, counted at open)
  double fps;             // average frame rate (frames per second)
  char format[32];        // demuxer's short name ("mov,mp4,m4a,3gp,3g2,mj2" is reported "mp4")
  char codec[32];         // decoder's short name ("h264", "cinepak")
  char pix_fmt[32];       // the stream's pixel format ("yuv420p")
  double duration_s;      // container duration in seconds (0 when unknown)
} retex_video_stream_info;

typedef struct retex_video_reader retex_video_reader;  // opaque
typedef struct retex_video_writer retex_video_writer;  // opaque

typedef struct retex_video_write_params {
  int width, height;     // frame size (even: yuv420p)
  double fps;            // frame rate
  int crf;               // x264 constant rate factor (0..51, lower = better)
  const char* preset;    // x264 preset ("medium", "fast", ...)
  const char* format;    // container short name ("mp4")
} retex_video_write_params;

typedef struct retex_video_api {
  int abi_version;  // RETEX_VIDEO_ABI_VERSION
  const char* (*ffmpeg_versions)(void);  // "libavformat 59.27.100, libavcodec ..."

  // Opens a file, or (`path` NULL) `size` bytes at `data` that must outlive the reader.
  retex_video_reader* (*open_reader)(const char* path, const void* data, size_t size, retex_video_status* st);
  void (*reader_info)(const retex_video_reader* r, retex_video_stream_info* out);
  // Decodes the next frame into `bgr` (height rows of `stride` bytes, 3 bytes a pixel, BGR).
  // Returns 1 (a frame), 0 (end of stream) or -1 (error, st set).
  int (*read_frame)(retex_video_reader* r, uint8_t* bgr, size_t stride, retex_video_status* st);
  // The next read_frame returns frame `index` (0-based, < frame_count). 0 ok, -1 error.
  int (*seek)(retex_video_reader* r, int index, retex_video_status* st);
  void (*close_reader)(retex_video_reader* r);

  // Opens `path` for writing (the caller renames it into place after finish).
  retex_video_writer* (*open_writer)(const char* path, const retex_video_write_params* p, retex_video_status* st);
  int (*write_frame)(retex_video_writer* w, const uint8_t* bgr, size_t stride, retex_video_status* st);
  // Flushes the encoder and writes the trailer (faststart: moves the index to the front).
  int (*finish_writer)(retex_video_writer* w, retex_video_status* st);
  void (*close_writer)(retex_video_writer* w);  // frees; an unfinished file is left for the caller to delete
} retex_video_api;

// The module's one exported symbol.
typedef const retex_video_api* (*retex_video_api_fn)(void);
#define RETEX_VIDEO_API_SYMBOL "retex_video_ffmpeg_api"

#ifdef __cplusplus
}
#endif
