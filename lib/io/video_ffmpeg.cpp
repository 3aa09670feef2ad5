// The FFmpeg video module (shared MODULE `retex_video_ffmpeg`, loaded by lib/io/video.cpp
// with dlopen on the first video file; see video_plugin.h for why it is separate). Demuxes
// with libavformat, decodes / encodes with libavcodec (H.264 through libx264), converts
// pixels with libswscale. It uses nothing of retex but video_plugin.h: errors come back as
// retex_video_status, never as C++ exceptions across the C ABI.
#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <new>
#include <string>
#include <vector>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/avutil.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include "io/video_plugin.h"

#define RETEX_EXPORT extern "C" __attribute__((visibility("default")))

namespace {

// Largest frame the module decodes or encodes: 2^26 pixels (8192 x 8192; 8K UHD is 2^25), at
// most 16384 a side.
constexpr long long kMaxPixels = 8192LL * 8192LL;
constexpr int kMaxSide = 16384;
constexpr size_t kMaxAlloc = size_t(256) << 20;
// Other pixel formats than 8-bit planar YUV go through swscale (exact for RGB formats).
constexpr int kDecodeSwsFlags = SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INT;

// 8-bit planar Y'CbCr (4:2:0, 4:2:2, 4:4:4) -> BGR24 with the stream's matrix and range,
// chroma replicated (nearest, as OpenCV's cvtColor YUV2BGR_I420 and swscale's fast path do),
// 14-bit fixed point. swscale has no fast path for 4:4:4 and its accurate paths cost ~10 ns a
// pixel here; this loop vectorizes (~1 ns a pixel).
bool planarYuvLayout(AVPixelFormat f, int& sx, int& sy, bool& full) {
  full = false;
  switch (f) {
    case AV_PIX_FMT_YUVJ420P: full = true; [[fallthrough]];
    case AV_PIX_FMT_YUV420P: sx = sy = 1; return true;
    case AV_PIX_FMT_YUVJ422P: full = true; [[fallthrough]];
    case AV_PIX_FMT_YUV422P: sx = 1, sy = 0; return true;
    case AV_PIX_FMT_YUVJ444P: full = true; [[fallthrough]];
    case AV_PIX_FMT_YUV444P: sx = sy = 0; return true;
    default: return false;
  }
}

void yuvToBgr(const AVFrame* f, int sx, int sy, bool full, int space, std::uint8_t* bgr, size_t stride) {
  double kr = 0.299, kb = 0.114;  // BT.601
  if (space == AVCOL_SPC_BT709) kr = 0.2126, kb = 0.0722;
  else if (space == AVCOL_SPC_BT2020_NCL || space == AVCOL_SPC_BT2020_CL) kr = 0.2627, kb = 0.0593;
  else if (space == AVCOL_SPC_FCC) kr = 0.30, kb = 0.11;
  else if (space == AVCOL_SPC_SMPTE240M) kr = 0.212, kb = 0.087;
  const double kg = 1 - kr - kb;
  const double ys = full ? 1.0 : 255.0 / 219.0, cs = full ? 1.0 : 255.0 / 224.0;
  constexpr int kShift = 14;
  constexpr double kOne = 1 << kShift;
  const int y_off = full ? 0 : 16;
  const int cy = int(std::lround(ys * kOne));
  const int crv = int(std::lround(2 * (1 - kr) * cs * kOne));
  const int cbu = int(std::lround(2 * (1 - kb) * cs * kOne));
  const int cgu = int(std::lround(2 * (1 - kb) * kb / kg * cs * kOne));
  const int cgv = int(std::lround(2 * (1 - kr) * kr / kg * cs * kOne));
  // Per-byte tables (the rounding folded into the luma one) and a clamp table: three adds, three
  // shifts and three lookups a pixel.
  int ytab[256], butab[256], gutab[256], gvtab[256], rvtab[256];
  for (int i = 0; i < 256; ++i) {
    ytab[i] = (i - y_off) * cy + (1 << (kShift - 1));
    butab[i] = cbu * (i - 128);
    gutab[i] = -cgu * (i - 128);
    gvtab[i] = -cgv * (i - 128);
    rvtab[i] = crv * (i - 128);
  }
  // (Y' + chroma) >> 14 lies in -384 .. 639 for every matrix above, in either range.
  std::uint8_t clip_storage[1024];
  for (int i = 0; i < 1024; ++i) clip_storage[i] = static_cast<std::uint8_t>(std::clamp(i - 384, 0, 255));
  const std::uint8_t* clip = clip_storage + 384;
  const int w = f->width, h = f->height;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* yp = f->data[0] + static_cast<std::ptrdiff_t>(y) * f->linesize[0];
    const std::uint8_t* up = f->data[1] + static_cast<std::ptrdiff_t>(y >> sy) * f->linesize[1];
    const std::uint8_t* vp = f->data[2] + static_cast<std::ptrdiff_t>(y >> sy) * f->linesize[2];
    std::uint8_t* out = bgr + static_cast<size_t>(y) * stride;
    for (int x = 0; x < w; ++x) {
      const int yy = ytab[yp[x]];
      const int u = up[x >> sx], v = vp[x >> sx];
      out[3 * x + 0] = clip[(yy + butab[u]) >> kShift];
      out[3 * x + 1] = clip[(yy + gutab[u] + gvtab[v]) >> kShift];
      out[3 * x + 2] = clip[(yy + rvtab[v]) >> kShift];
    }
  }
}

void setStatus(retex_video_status* st, int code, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
void setStatus(retex_video_status* st, int code, const char* fmt, ...) {
  if (!st) return;
  st->code = code;
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(st->message, sizeof st->message, fmt, ap);
  va_end(ap);
}

std::string avError(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(err, buf, sizeof buf);
  return buf;
}

// Input bytes: a file read with stdio, or a buffer in memory; both through one AVIOContext,
// so no FFmpeg protocol is ever opened (protocol_whitelist is empty: playlists such as HLS or
// concat cannot make the demuxer open other files).
struct Input {
  FILE* file = nullptr;
  const std::uint8_t* data = nullptr;
  std::int64_t size = 0, pos = 0;

  static int read(void* opaque, std::uint8_t* buf, int n) {
    auto* in = static_cast<Input*>(opaque);
    if (in->file) {
      const size_t got = std::fread(buf, 1, static_cast<size_t>(n), in->file);
      if (got == 0) return std::ferror(in->file) ? AVERROR(EIO) : AVERROR_EOF;
      return static_cast<int>(got);
    }
    const std::int64_t left = in->size - in->pos;
    if (left <= 0) return AVERROR_EOF;
    const int k = static_cast<int>(std::min<std::int64_t>(n, left));
    std::memcpy(buf, in->data + in->pos, static_cast<size_t>(k));
    in->pos += k;
    return k;
  }
  static std::int64_t seek(void* opaque, std::int64_t offset, int whence) {
    auto* in = static_cast<Input*>(opaque);
    whence &= ~AVSEEK_FORCE;
    if (whence == AVSEEK_SIZE) return in->size;
    std::int64_t base = 0;
    if (whence == SEEK_CUR)
      base = in->file ? ftello(in->file) : in->pos;
    else if (whence == SEEK_END)
      base = in->size;
    else if (whence != SEEK_SET)
      return AVERROR(EINVAL);
    const std::int64_t target = base + offset;
    if (target < 0) return AVERROR(EINVAL);
    if (in->file) {
      if (fseeko(in->file, static_cast<off_t>(target), SEEK_SET) != 0) return AVERROR(errno);
      return target;
    }
    in->pos = target;
    return target;
  }
};

// Demuxers that are not video containers: still images (FFmpeg reads a lone PNG or JPEG as a
// one-frame "video"), ANSI art (the tty demuxer claims any .txt file) and the like.
bool isNonVideoDemuxer(const char* name) {
  const std::string n = name ? name : "";
  if (n.size() >= 5 && n.compare(n.size() - 5, 5, "_pipe") == 0) return true;
  static const char* const kRefused[] = {"image2", "tty", "bin", "xbin", "adf", "idf", "lavfi", "concat",
                                         "hls", "dash", "ffmetadata", "gif", "apng"};
  for (const char* r : kRefused)
    if (n == r) return true;
  return false;
}

std::string shortFormat(const AVFormatContext* fmt) {
  const std::string name = fmt->iformat->name;
  if (name.find("mp4") != std::string::npos) {
    const AVDictionaryEntry* brand = av_dict_get(fmt->metadata, "major_brand", nullptr, 0);
    if (brand && std::strncmp(brand->value, "qt", 2) == 0) return "mov";
    return "mp4";
  }
  if (name.find("matroska") != std::string::npos) {
    const AVDictionaryEntry* doctype = av_dict_get(fmt->metadata, "DOCTYPE", nullptr, AV_DICT_IGNORE_SUFFIX);
    return doctype && std::strcmp(doctype->value, "webm") == 0 ? "webm" : "mkv";
  }
  return name.substr(0, name.find(','));
}

void copyName(char (&dst)[32], const std::string& src) {
  std::snprintf(dst, sizeof dst, "%s", src.c_str());
}

}  // namespace

struct retex_video_reader {
  Input input;
  AVIOContext* avio = nullptr;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* dec = nullptr;
  AVPacket* pkt = nullptr;
  AVFrame* frame = nullptr;
  SwsContext* sws = nullptr;
  int stream = -1;
  bool memory = false;
  retex_video_stream_info info{};
  std::vector<std::int64_t> pts;  // presentation time stamps of the frames, in presentation order
  struct Key {
    std::int64_t pts, dts;  // a key frame's time stamps (dts: where av_seek_frame lands)
  };
  std::vector<Key> keys;          // key frames, by pts
  bool pts_unusable = false;      // time stamps repeat: frames are found by decoding from the start
  bool seek_fallback = false;     // this seek already restarted from the first frame
  bool demux_seeked = false;      // this seek went through av_seek_frame
  int cached_space = -1, cached_range = -1;  // colour details set on `sws`
  int next = 0;                   // index of the frame the next read returns
  std::int64_t skip_before = INT64_MIN;  // after a seek: decoded frames earlier than this are dropped
  bool flushed = false;           // the demuxer is exhausted and the decoder was sent the flush packet

  ~retex_video_reader() {
    closeStreams();
    if (input.file) std::fclose(input.file);
  }

  void closeStreams() {
    sws_freeContext(sws);
    sws = nullptr;
    cached_space = cached_range = -1;
    av_frame_free(&frame);
    av_packet_free(&pkt);
    avcodec_free_context(&dec);
    avformat_close_input(&fmt);
    if (avio) {
      av_freep(&avio->buffer);
      avio_context_free(&avio);
    }
  }

  // (Re)opens the demuxer and the decoder at the start of the stream. Returns false with `st` set.
  bool openStreams(retex_video_status* st) {
    closeStreams();
    if (input.file) {
      if (fseeko(input.file, 0, SEEK_SET) != 0) {
        setStatus(st, 2, "cannot read the file: %s", std::strerror(errno));
        return false;
      }
    }
    input.pos = 0;
    constexpr int kBuffer = 1 << 16;
    auto* buffer = static_cast<std::uint8_t*>(av_malloc(kBuffer));
    if (!buffer) return setStatus(st, 1, "out of memory opening the video"), false;
    avio = avio_alloc_context(buffer, kBuffer, 0, &input, &Input::read, nullptr, &Input::seek);
    if (!avio) {
      av_free(buffer);
      return setStatus(st, 1, "out of memory opening the video"), false;
    }
    fmt = avformat_alloc_context();
    if (!fmt) return setStatus(st, 1, "out of memory opening the video"), false;
    fmt->pb = avio;
    fmt->flags |= AVFMT_FLAG_CUSTOM_IO;
    fmt->protocol_whitelist = av_strdup("");
    const AVInputFormat* ifmt = nullptr;
    int err = av_probe_input_buffer2(avio, &ifmt, nullptr, fmt, 0, 0);
    if (err < 0 || !ifmt) {
      setStatus(st, 2, "not a video file FFmpeg can read (%s)", err < 0 ? avError(err).c_str() : "unknown format");
      return false;
    }
    if (isNonVideoDemuxer(ifmt->name)) {
      setStatus(st, 2, "not a video file: FFmpeg reads it as '%s'", ifmt->name);
      return false;
    }
    err = avformat_open_input(&fmt, nullptr, ifmt, nullptr);
    if (err < 0) {  // fmt is freed on failure
      setStatus(st, 2, "not a video file FFmpeg can read (%s: %s)", ifmt->name, avError(err).c_str());
      return false;
    }
    err = avformat_find_stream_info(fmt, nullptr);
    if (err < 0) {
      setStatus(st, 2, "cannot read the stream parameters (%s)", avError(err).c_str());
      return false;
    }
    const AVCodec* codec = nullptr;
    stream = av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
    if (stream == AVERROR_STREAM_NOT_FOUND) return setStatus(st, 2, "no video stream (%s)", shortFormat(fmt).c_str()), false;
    if (stream < 0 || !codec) {
      const AVCodecParameters* par = stream >= 0 ? fmt->streams[stream]->codecpar : nullptr;
      setStatus(st, 2, "no decoder for the video stream's codec '%s'", par ? avcodec_get_name(par->codec_id) : "?");
      return false;
    }
    AVStream* vs = fmt->streams[stream];
    if (vs->disposition & AV_DISPOSITION_ATTACHED_PIC) return setStatus(st, 2, "the only video stream is a cover picture"), false;
    for (unsigned i = 0; i < fmt->nb_streams; ++i)
      if (static_cast<int>(i) != stream) fmt->streams[i]->discard = AVDISCARD_ALL;
    const AVCodecParameters* par = vs->codecpar;
    if (par->width <= 0 || par->height <= 0 || par->width > kMaxSide || par->height > kMaxSide ||
        static_cast<long long>(par->width) * par->height > kMaxPixels) {
      setStatus(st, 2, "unsupported frame size %dx%d (at most %dx%d, %lld pixels)", par->width, par->height, kMaxSide,
                kMaxSide, kMaxPixels);
      return false;
    }
    dec = avcodec_alloc_context3(codec);
    if (!dec) return setStatus(st, 1, "out of memory opening the decoder"), false;
    err = avcodec_parameters_to_context(dec, par);
    if (err < 0) return setStatus(st, 2, "bad codec parameters (%s)", avError(err).c_str()), false;
    dec->thread_count = memory ? 1 : 0;  // 0: FFmpeg picks; frame threading keeps the output identical
    dec->err_recognition |= AV_EF_EXPLODE | AV_EF_CRCCHECK | AV_EF_BITSTREAM;  // corrupt data is an error, not concealed
    dec->pkt_timebase = vs->time_base;
    err = avcodec_open2(dec, codec, nullptr);
    if (err < 0) return setStatus(st, 2, "cannot open the %s decoder (%s)", codec->name, avError(err).c_str()), false;
    pkt = av_packet_alloc();
    frame = av_frame_alloc();
    if (!pkt || !frame) return setStatus(st, 1, "out of memory"), false;
    next = 0;
    skip_before = INT64_MIN;
    flushed = false;
    demux_seeked = false;
    slot_next = ahead_slot_index = 0;
    cur_valid = ahead_valid = coded_done = false;
    return true;
  }

  // Demuxes the whole stream once: the frames' time stamps (for exact counts and seeks).
  bool indexFrames(retex_video_status* st) {
    pts.clear();
    keys.clear();
    bool corrupt = false;
    std::int64_t last = INT64_MIN, packets = 0;  // packets: discarded ones (before an edit list's start) too
    for (;;) {
      const int err = av_read_frame(fmt, pkt);
      if (err == AVERROR_EOF) break;
      if (err < 0) {
        av_packet_unref(pkt);
        if (err == AVERROR(EAGAIN)) continue;
        setStatus(st, 2, "cannot demux the file after %zu frames (%s)", pts.size(), avError(err).c_str());
        return false;
      }
      if (pkt->stream_index == stream) {
        ++packets;
        if (pkt->flags & AV_PKT_FLAG_CORRUPT) corrupt = true;
      }
      if (pkt->stream_index == stream && !(pkt->flags & AV_PKT_FLAG_DISCARD)) {
        std::int64_t t = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
        if (t == AV_NOPTS_VALUE) t = last == INT64_MIN ? 0 : last + 1;
        last = std::max(last, t);
        pts.push_back(t);
        if (pkt->flags & AV_PKT_FLAG_KEY) keys.push_back({t, pkt->dts != AV_NOPTS_VALUE ? pkt->dts : t});
        if (pts.size() > static_cast<size_t>(INT_MAX / 2)) return setStatus(st, 2, "too many frames"), false;
      }
      av_packet_unref(pkt);
    }
    const AVStream* vs = fmt->streams[stream];
    std::sort(pts.begin(), pts.end());
    const AVRational rate = vs->avg_frame_rate.num > 0 && vs->avg_frame_rate.den > 0 ? vs->avg_frame_rate : vs->r_frame_rate;
    const bool counts_frames = rate.num > 0 && rate.den > 0 && std::fabs(av_q2d(vs->time_base) * av_q2d(rate) - 1) < 1e-3;
    slot_mode = !corrupt && counts_frames && !pts.empty() && vs->nb_frames > static_cast<std::int64_t>(pts.size()) &&
                vs->nb_frames <= INT_MAX / 2 && vs->duration == vs->nb_frames && pts.back() - pts.front() < vs->nb_frames &&
                std::adjacent_find(pts.begin(), pts.end()) == pts.end();
    if (corrupt || (!slot_mode && vs->nb_frames > 0 && packets < vs->nb_frames)) {
      setStatus(st, 2, "truncated: the container declares %lld frames, %lld are present%s",
                static_cast<long long>(vs->nb_frames), static_cast<long long>(packets), corrupt ? " (some cut short)" : "");
      return false;
    }
    if (pts.empty()) return setStatus(st, 2, "the video stream has no frames"), false;
    std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) { return a.pts < b.pts; });
    if (std::adjacent_find(pts.begin(), pts.end()) != pts.end()) {
      // Time stamps that repeat cannot tell frames apart: number them in order instead.
      for (size_t i = 0; i < pts.size(); ++i) pts[i] = static_cast<std::int64_t>(i);
      pts_unusable = true;
    }
    return true;
  }
  void describe() {
    const AVStream* vs = fmt->streams[stream];
    info.width = vs->codecpar->width;
    info.height = vs->codecpar->height;
    info.frame_count = slot_mode ? static_cast<int>(vs->nb_frames) : static_cast<int>(pts.size());
    AVRational rate = vs->avg_frame_rate;
    if (rate.num <= 0 || rate.den <= 0) rate = vs->r_frame_rate;
    double fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
    const double duration = fmt->duration > 0 ? fmt->duration / double(AV_TIME_BASE) : 0.0;
    if (!(fps > 0) || !std::isfinite(fps)) fps = duration > 0 ? info.frame_count / duration : 0.0;
    info.fps = fps;
    info.duration_s = duration;
    copyName(info.format, shortFormat(fmt));
    copyName(info.codec, dec->codec->name);
    const char* pf = av_get_pix_fmt_name(static_cast<AVPixelFormat>(vs->codecpar->format));
    copyName(info.pix_fmt, pf ? pf : "unknown");
  }

  // Frame -> BGR24 into the caller's buffer.
  bool convert(std::uint8_t* bgr, size_t stride, retex_video_status* st) {
    if (frame->width != info.width || frame->height != info.height) {
      setStatus(st, 2, "frame %d is %dx%d; the stream is %dx%d (size changes are not supported)", next, frame->width,
                frame->height, info.width, info.height);
      return false;
    }
    const auto src_fmt = static_cast<AVPixelFormat>(frame->format);
    // The stream's colour matrix and range (untagged: BT.601 below 720 lines, BT.709 from 720 up).
    int space = frame->colorspace;
    if (space == AVCOL_SPC_UNSPECIFIED || space == AVCOL_SPC_RESERVED || space <= 0 || space > AVCOL_SPC_BT2020_CL)
      space = frame->height >= 720 ? AVCOL_SPC_BT709 : AVCOL_SPC_SMPTE170M;
    int sx = 0, sy = 0;
    bool full_yuv = false;
    if (planarYuvLayout(src_fmt, sx, sy, full_yuv)) {
      yuvToBgr(frame, sx, sy, full_yuv || frame->color_range == AVCOL_RANGE_JPEG, space, bgr, stride);
      return true;
    }
    SwsContext* const old = sws;
    sws = sws_getCachedContext(sws, frame->width, frame->height, src_fmt, info.width, info.height, AV_PIX_FMT_BGR24,
                               kDecodeSwsFlags, nullptr,
                               nullptr, nullptr);
    if (!sws) return setStatus(st, 2, "cannot convert pixel format '%s' to BGR", av_get_pix_fmt_name(src_fmt)), false;
    const int full_in = frame->color_range == AVCOL_RANGE_JPEG || src_fmt == AV_PIX_FMT_YUVJ420P ||
                        src_fmt == AV_PIX_FMT_YUVJ422P || src_fmt == AV_PIX_FMT_YUVJ444P;
    int *inv_table = nullptr, *table = nullptr, src_range = 0, dst_range = 0, brightness = 0, contrast = 0, saturation = 0;
    if ((sws != old || space != cached_space || full_in != cached_range) &&
        sws_getColorspaceDetails(sws, &inv_table, &src_range, &table, &dst_range, &brightness, &contrast, &saturation) >=
            0) {
      sws_setColorspaceDetails(sws, sws_getCoefficients(space), full_in, table, 1, brightness, contrast, saturation);
      cached_space = space;
      cached_range = full_in;
    }
    std::uint8_t* dst[4] = {bgr, nullptr, nullptr, nullptr};
    int dst_stride[4] = {static_cast<int>(stride), 0, 0, 0};
    const int rows = sws_scale(sws, frame->data, frame->linesize, 0, frame->height, dst, dst_stride);
    if (rows != info.height) return setStatus(st, 2, "pixel conversion failed at frame %d", next), false;
    return true;
  }

  std::int64_t framePts() const {
    std::int64_t t = frame->pts;
    if (t == AV_NOPTS_VALUE) t = frame->best_effort_timestamp;
    return t;
  }

  // A decoding error while skipping to the target of a demuxer seek: frames before a key frame
  // in presentation order may reference what came before it (open GOPs, recovery points),
  // which is an error under AV_EF_EXPLODE. Not the file's fault: restartSeek decodes from the
  // first frame instead, where an error is one.
  bool seekError() const { return demux_seeked && !seek_fallback && skip_before != INT64_MIN; }
  bool restartSeek(retex_video_status* st) {
    const int index = next;
    const std::int64_t target = skip_before;
    if (!openStreams(st)) return false;
    seek_fallback = true;
    next = index;
    skip_before = target;
    return true;
  }

  // The next coded frame (decode order index `next`): 1 frame, 0 end, -1 error.
  int decodeNext(std::uint8_t* bgr, size_t stride, retex_video_status* st) {
    for (;;) {
      int err = avcodec_receive_frame(dec, frame);
      if (err == 0) {
        if (frame->flags & AV_FRAME_FLAG_CORRUPT || frame->decode_error_flags) {
          av_frame_unref(frame);
          if (seekError()) {
            if (!restartSeek(st)) return -1;
            continue;
          }
          setStatus(st, 2, "corrupt frame data at frame %d", next);
          return -1;
        }
        const std::int64_t t = framePts();
        if (!pts_unusable && skip_before != INT64_MIN && t != AV_NOPTS_VALUE) {
          if (t < skip_before) {
            av_frame_unref(frame);
            continue;
          }
          if (t > skip_before) {  // the seek landed past the target: decode from the first frame instead
            av_frame_unref(frame);
            if (seek_fallback) {
              setStatus(st, 2, "cannot seek to frame %d: no frame has its time stamp", next);
              return -1;
            }
            if (!restartSeek(st)) return -1;
            continue;
          }
        }
        skip_before = INT64_MIN;
        seek_fallback = false;
        demux_seeked = false;
        if (next >= coded() || !bgr) {  // more frames than the index held: the count would be wrong
          av_frame_unref(frame);
          setStatus(st, 2, "the stream decodes to more than the %d frames it holds", coded());
          return -1;
        }
        const bool ok = convert(bgr, stride, st);
        av_frame_unref(frame);
        if (!ok) return -1;
        ++next;
        return 1;
      }
      if (err == AVERROR_EOF) {
        if (next < coded()) {
          setStatus(st, 2, "the stream ended after %d of its %d frames (truncated or corrupt)", next, coded());
          return -1;
        }
        return 0;
      }
      if (err != AVERROR(EAGAIN)) {
        if (seekError()) {
          if (!restartSeek(st)) return -1;
          continue;
        }
        setStatus(st, 2, "cannot decode frame %d (%s)", next, avError(err).c_str());
        return -1;
      }
      if (flushed) {  // EAGAIN after the flush packet: nothing more can come
        setStatus(st, 2, "the decoder stalled at frame %d", next);
        return -1;
      }
      // The decoder wants input.
      for (;;) {
        err = av_read_frame(fmt, pkt);
        if (err == AVERROR(EAGAIN)) continue;
        if (err == AVERROR_EOF) {
          flushed = true;
          err = avcodec_send_packet(dec, nullptr);
          if (err < 0 && err != AVERROR_EOF) {
            setStatus(st, 2, "cannot decode frame %d (%s)", next, avError(err).c_str());
            return -1;
          }
          break;
        }
        if (err < 0) {
          setStatus(st, 2, "cannot demux frame %d (%s)", next, avError(err).c_str());
          return -1;
        }
        if (pkt->stream_index != stream) {  // discard-flagged packets still go in: the decoder drops their frames
          av_packet_unref(pkt);
          continue;
        }
        err = avcodec_send_packet(dec, pkt);
        av_packet_unref(pkt);
        if (err < 0 && err != AVERROR(EAGAIN)) {
          if (seekError()) {
            if (!restartSeek(st)) return -1;
            break;
          }
          setStatus(st, 2, "corrupt data at frame %d (%s)", next, avError(err).c_str());
          return -1;
        }
        break;
      }
    }
  }

  // The next decodeNext returns coded frame `index`.
  int seekCoded(int index, retex_video_status* st) {
    if (index < 0 || index >= coded()) {
      setStatus(st, 2, "frame %d is out of range (0..%d)", index, coded() - 1);
      return -1;
    }
    if (index == next && skip_before == INT64_MIN) return 0;
    seek_fallback = false;
    if (pts_unusable) {  // decode from the start, counting frames
      if (!openStreams(st)) return -1;
      std::vector<std::uint8_t> scratch(static_cast<size_t>(info.width) * 3 * static_cast<size_t>(info.height));
      for (int i = 0; i < index; ++i)
        if (decodeNext(scratch.data(), static_cast<size_t>(info.width) * 3, st) != 1) return -1;
      return 0;
    }
    const std::int64_t target = pts[static_cast<size_t>(index)];
    // The last key frame shown at or before the target; after it (closed GOPs) every frame in
    // decode order is shown later, so decoding on from it and dropping earlier frames reaches
    // the target. Where that does not hold (open GOPs, recovery points), decodeNext sees it
    // overshoot or fail and restarts from the first frame.
    auto it = std::upper_bound(keys.begin(), keys.end(), target, [](std::int64_t t, const Key& k) { return t < k.pts; });
    if (index > next && next < coded() && skip_before == INT64_MIN &&
        (it == keys.begin() || std::prev(it)->pts <= pts[static_cast<size_t>(next)])) {
      // Forward with no key frame in between: decoding on is the shortest way.
      seek_fallback = false;
      skip_before = target;
      next = index;
      return 0;
    }
    // From the first key frame: reopening is exact and costs no more than a demuxer seek.
    const bool from_start = index == 0 || it == keys.begin() || (std::prev(it) == keys.begin() && it[-1].pts == pts.front()) ||
                            av_seek_frame(fmt, stream, std::prev(it)->dts, AVSEEK_FLAG_BACKWARD) < 0;
    if (from_start) {
      if (!openStreams(st)) return -1;
    } else {
      avcodec_flush_buffers(dec);
      flushed = false;
      demux_seeked = true;
    }
    next = index;
    skip_before = index == 0 ? INT64_MIN : target;
    return 0;
  }

  int coded() const { return static_cast<int>(pts.size()); }

  // Frame slots (AVI "drop frames": empty chunks that repeat the previous frame, which FFmpeg's
  // demuxer skips): a stream whose time stamps count frames (time base = 1 / rate) and whose
  // header declares more frames than are coded, over its whole duration, has one slot per
  // declared frame; a slot without a coded frame shows the last one before it.
  int slotOf(int coded_index) const { return static_cast<int>(pts[static_cast<size_t>(coded_index)] - pts.front()); }

  bool copyOut(const std::vector<std::uint8_t>& from, std::uint8_t* bgr, size_t stride) const {
    const size_t row = static_cast<size_t>(info.width) * 3;
    for (int y = 0; y < info.height; ++y) std::memcpy(bgr + y * stride, from.data() + y * row, row);
    return true;
  }

  int readFrame(std::uint8_t* bgr, size_t stride, retex_video_status* st) {
    if (!slot_mode) return decodeNext(bgr, stride, st);
    if (slot_next >= info.frame_count) return 0;
    const size_t row = static_cast<size_t>(info.width) * 3, bytes = row * static_cast<size_t>(info.height);
    for (;;) {
      if (!ahead_valid && !coded_done) {
        if (ahead_slot_index >= coded()) {
          coded_done = true;
          if (decodeNext(nullptr, 0, st) < 0) return -1;  // the stream must end here
        } else {
          ahead.resize(bytes);
          const int got = decodeNext(ahead.data(), row, st);
          if (got < 0) return -1;
          if (got == 0) {
            coded_done = true;
          } else {
            ahead_valid = true;
            ahead_slot = slotOf(ahead_slot_index++);
          }
        }
      }
      if (ahead_valid && (ahead_slot <= slot_next || !cur_valid)) {
        cur.swap(ahead);
        cur_valid = true;
        ahead_valid = false;
        continue;
      }
      break;
    }
    if (!cur_valid) return setStatus(st, 2, "no coded frame for frame %d", slot_next), -1;
    copyOut(cur, bgr, stride);
    ++slot_next;
    return 1;
  }

  int seekTo(int index, retex_video_status* st) {
    if (index < 0 || index >= info.frame_count) {
      setStatus(st, 2, "frame %d is out of range (0..%d)", index, info.frame_count - 1);
      return -1;
    }
    if (!slot_mode) return seekCoded(index, st);
    // The last coded frame at or before the slot.
    const std::int64_t t = pts.front() + index;
    const int k = std::max(0, static_cast<int>(std::upper_bound(pts.begin(), pts.end(), t) - pts.begin()) - 1);
    if (seekCoded(k, st) < 0) return -1;
    slot_next = index;
    ahead_slot_index = k;
    cur_valid = ahead_valid = coded_done = false;
    return 0;
  }

  bool slot_mode = false;
  int slot_next = 0;         // slot the next readFrame returns
  int ahead_slot_index = 0;  // coded index of the next frame decoded into `ahead`
  int ahead_slot = 0;        // slot of the frame in `ahead`
  bool cur_valid = false, ahead_valid = false, coded_done = false;
  std::vector<std::uint8_t> cur, ahead;  // the frame shown now, the next coded frame (BGR)
};

struct retex_video_writer {
  AVFormatContext* oc = nullptr;
  AVCodecContext* enc = nullptr;
  AVStream* st = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* pkt = nullptr;
  SwsContext* sws = nullptr;
  std::int64_t next_pts = 0;
  bool header_written = false;

  ~retex_video_writer() {
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&pkt);
    avcodec_free_context(&enc);
    if (oc) {
      if (oc->pb) avio_closep(&oc->pb);
      avformat_free_context(oc);
    }
  }

  int drain(retex_video_status* s) {
    for (;;) {
      int err = avcodec_receive_packet(enc, pkt);
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return 0;
      if (err < 0) return setStatus(s, 1, "the H.264 encoder failed (%s)", avError(err).c_str()), -1;
      av_packet_rescale_ts(pkt, enc->time_base, st->time_base);
      pkt->stream_index = st->index;
      err = av_interleaved_write_frame(oc, pkt);
      av_packet_unref(pkt);
      if (err < 0) return setStatus(s, 1, "cannot write the video (%s)", avError(err).c_str()), -1;
    }
  }
};

namespace {

const char* ffmpegVersions() {
  static char buf[160];
  std::snprintf(buf, sizeof buf, "libavformat %s, libavcodec %s, libswscale %s, libavutil %s", AV_STRINGIFY(LIBAVFORMAT_VERSION),
                AV_STRINGIFY(LIBAVCODEC_VERSION), AV_STRINGIFY(LIBSWSCALE_VERSION), AV_STRINGIFY(LIBAVUTIL_VERSION));
  return buf;
}

retex_video_reader* openReader(const char* path, const void* data, size_t size, retex_video_status* st) {
  setStatus(st, 0, "%s", "");
  auto* r = new (std::nothrow) retex_video_reader;
  if (!r) return setStatus(st, 1, "out of memory"), nullptr;
  if (path) {
    r->input.file = std::fopen(path, "rb");
    if (!r->input.file) {
      setStatus(st, 2, "cannot open the file: %s", std::strerror(errno));
      delete r;
      return nullptr;
    }
    if (fseeko(r->input.file, 0, SEEK_END) == 0) r->input.size = ftello(r->input.file);
    if (r->input.size <= 0) {
      setStatus(st, 2, "%s", r->input.size == 0 ? "file is empty" : "cannot read the file");
      delete r;
      return nullptr;
    }
  } else {
    r->memory = true;
    r->input.data = static_cast<const std::uint8_t*>(data);
    r->input.size = static_cast<std::int64_t>(size);
    if (size == 0) {
      setStatus(st, 2, "file is empty");
      delete r;
      return nullptr;
    }
  }
  const bool ok = r->openStreams(st) && r->indexFrames(st);
  if (ok) r->describe();
  if (!ok || !r->openStreams(st)) {  // reopened: reading starts at the first packet again
    delete r;
    return nullptr;
  }
  return r;
}

void readerInfo(const retex_video_reader* r, retex_video_stream_info* out) { *out = r->info; }

int readFrame(retex_video_reader* r, std::uint8_t* bgr, size_t stride, retex_video_status* st) {
  return r->readFrame(bgr, stride, st);
}

int seekReader(retex_video_reader* r, int index, retex_video_status* st) { return r->seekTo(index, st); }

void closeReader(retex_video_reader* r) { delete r; }

retex_video_writer* openWriter(const char* path, const retex_video_write_params* p, retex_video_status* s) {
  setStatus(s, 0, "%s", "");
  if (p->width <= 0 || p->height <= 0 || p->width % 2 || p->height % 2 ||
      static_cast<long long>(p->width) * p->height > kMaxPixels) {
    setStatus(s, 2, "H.264 yuv420p needs an even frame size up to %lld pixels, got %dx%d", kMaxPixels, p->width, p->height);
    return nullptr;
  }
  auto* w = new (std::nothrow) retex_video_writer;
  if (!w) return setStatus(s, 1, "out of memory"), nullptr;
  auto fail = [&](int code, const std::string& msg) {
    setStatus(s, code, "%s", msg.c_str());
    delete w;
    return static_cast<retex_video_writer*>(nullptr);
  };
  const std::string url = std::string("file:") + path;
  int err = avformat_alloc_output_context2(&w->oc, nullptr, p->format, url.c_str());
  if (err < 0 || !w->oc) return fail(1, std::string("no '") + p->format + "' muxer in this FFmpeg (" + avError(err) + ")");
  const AVCodec* codec = avcodec_find_encoder_by_name("libx264");
  if (!codec) codec = avcodec_find_encoder(AV_CODEC_ID_H264);
  if (!codec) return fail(1, "this FFmpeg has no H.264 encoder (Debian's libavcodec59 has libx264)");
  w->st = avformat_new_stream(w->oc, nullptr);
  w->enc = avcodec_alloc_context3(codec);
  w->frame = av_frame_alloc();
  w->pkt = av_packet_alloc();
  if (!w->st || !w->enc || !w->frame || !w->pkt) return fail(1, "out of memory");
  const AVRational rate = av_d2q(p->fps, 1001000);
  AVCodecContext* enc = w->enc;
  enc->width = p->width;
  enc->height = p->height;
  enc->pix_fmt = AV_PIX_FMT_YUV420P;
  enc->framerate = rate;
  enc->time_base = av_inv_q(rate);
  enc->gop_size = std::max(1, static_cast<int>(std::lround(p->fps * 2)));  // a key frame every 2 s: cheap seeks
  enc->sample_aspect_ratio = AVRational{1, 1};
  // Tagged BT.709, limited range (what browsers assume for untagged HD; the conversion below uses it).
  enc->colorspace = AVCOL_SPC_BT709;
  enc->color_primaries = AVCOL_PRI_BT709;
  enc->color_trc = AVCOL_TRC_BT709;
  enc->color_range = AVCOL_RANGE_MPEG;
  if (w->oc->oformat->flags & AVFMT_GLOBALHEADER) enc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  AVDictionary* opts = nullptr;
  av_dict_set(&opts, "crf", std::to_string(p->crf).c_str(), 0);
  av_dict_set(&opts, "preset", p->preset, 0);
  av_dict_set(&opts, "profile", "high", 0);
  err = avcodec_open2(enc, codec, &opts);
  av_dict_free(&opts);
  if (err < 0) return fail(1, std::string("cannot open the ") + codec->name + " encoder (" + avError(err) + ")");
  err = avcodec_parameters_from_context(w->st->codecpar, enc);
  if (err < 0) return fail(1, "cannot set the stream parameters (" + avError(err) + ")");
  w->st->time_base = enc->time_base;
  w->st->avg_frame_rate = rate;
  err = avio_open(&w->oc->pb, url.c_str(), AVIO_FLAG_WRITE);
  if (err < 0) return fail(1, "cannot create the file (" + avError(err) + ")");
  AVDictionary* mux = nullptr;
  av_dict_set(&mux, "movflags", "+faststart", 0);  // the index first: plays while it downloads
  err = avformat_write_header(w->oc, &mux);
  av_dict_free(&mux);
  if (err < 0) return fail(1, "cannot write the header (" + avError(err) + ")");
  w->header_written = true;
  w->frame->format = AV_PIX_FMT_YUV420P;
  w->frame->width = p->width;
  w->frame->height = p->height;
  w->frame->colorspace = AVCOL_SPC_BT709;
  w->frame->color_range = AVCOL_RANGE_MPEG;
  if (av_frame_get_buffer(w->frame, 0) < 0) return fail(1, "out of memory");
  w->sws = sws_getContext(p->width, p->height, AV_PIX_FMT_BGR24, p->width, p->height, AV_PIX_FMT_YUV420P,
                          SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INP, nullptr, nullptr, nullptr);
  if (!w->sws) return fail(1, "cannot create the BGR -> yuv420p conversion");
  int *inv_table = nullptr, *table = nullptr, src_range = 0, dst_range = 0, b = 0, c = 0, sat = 0;
  if (sws_getColorspaceDetails(w->sws, &inv_table, &src_range, &table, &dst_range, &b, &c, &sat) >= 0)
    sws_setColorspaceDetails(w->sws, inv_table, 1, sws_getCoefficients(SWS_CS_ITU709), 0, b, c, sat);
  return w;
}

int writeFrame(retex_video_writer* w, const std::uint8_t* bgr, size_t stride, retex_video_status* s) {
  if (av_frame_make_writable(w->frame) < 0) return setStatus(s, 1, "out of memory"), -1;
  const std::uint8_t* src[4] = {bgr, nullptr, nullptr, nullptr};
  const int src_stride[4] = {static_cast<int>(stride), 0, 0, 0};
  sws_scale(w->sws, src, src_stride, 0, w->enc->height, w->frame->data, w->frame->linesize);
  w->frame->pts = w->next_pts++;
  const int err = avcodec_send_frame(w->enc, w->frame);
  if (err < 0) return setStatus(s, 1, "the H.264 encoder failed (%s)", avError(err).c_str()), -1;
  return w->drain(s);
}

int finishWriter(retex_video_writer* w, retex_video_status* s) {
  int err = avcodec_send_frame(w->enc, nullptr);
  if (err < 0 && err != AVERROR_EOF) return setStatus(s, 1, "the H.264 encoder failed (%s)", avError(err).c_str()), -1;
  if (w->drain(s) < 0) return -1;
  err = av_write_trailer(w->oc);
  if (err < 0) return setStatus(s, 1, "cannot finish the video (%s)", avError(err).c_str()), -1;
  err = avio_closep(&w->oc->pb);
  if (err < 0) return setStatus(s, 1, "cannot close the video file (%s)", avError(err).c_str()), -1;
  return 0;
}

void closeWriter(retex_video_writer* w) { delete w; }

const retex_video_api kApi = {
    RETEX_VIDEO_ABI_VERSION, ffmpegVersions, openReader,   readerInfo,   readFrame,  seekReader,
    closeReader,             openWriter,     writeFrame,   finishWriter, closeWriter,
};

}  // namespace

RETEX_EXPORT const retex_video_api* retex_video_ffmpeg_api(void) {
  // No single FFmpeg allocation over 256 MiB (the default cap is INT_MAX): demuxers size some
  // buffers from header fields, and an 893-byte AVI (fuzz_video) made the avi demuxer take
  // and touch 1.3 GB for 2.3 s. The largest legitimate buffer is a frame plane: at most
  // kMaxPixels x 2 bytes (16-bit 4:4:4) = 128 MiB.
  av_max_alloc(kMaxAlloc);
  av_log_set_level(AV_LOG_QUIET);  // errors come back as messages; FFmpeg's own log would go to stderr
  return &kApi;
}
