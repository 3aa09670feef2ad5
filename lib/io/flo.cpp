#include "io/flo.h"

#include <cstdint>
#include <cstring>

#include "core/error.h"
#include "core/fs.h"
#include "io/exr.h"
#include "io/io_util.h"

namespace retex::io {

namespace {
constexpr float kMagic = 202021.25f;

void checkFlow(const cv::Mat& flow, const std::string& what) {
  RETEX_CHECK_ARG(!flow.empty() && flow.channels() == 2 && (flow.depth() == CV_32F || flow.depth() == CV_64F), what,
                  "a flow field is a non-empty 2-channel float image");
}
}  // namespace

cv::Mat decodeFlo(std::string_view bytes, const std::string& subject) {
  if (bytes.size() < 12) throw InvalidInput("not a .flo file: shorter than its 12-byte header", subject);
  float magic;
  std::int32_t w, h;
  std::memcpy(&magic, bytes.data(), 4);
  std::memcpy(&w, bytes.data() + 4, 4);
  std::memcpy(&h, bytes.data() + 8, 4);
  if (magic != kMagic) throw InvalidInput("not a .flo file: bad magic (expected 202021.25, 'PIEH')", subject);
  if (w <= 0 || h <= 0 || w > kFloMaxSide || h > kFloMaxSide || static_cast<long long>(w) * h > kFloMaxPixels)
    throw InvalidInput("corrupt .flo file: size " + std::to_string(w) + "x" + std::to_string(h) + " out of range",
                       subject);
  const std::size_t payload = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 8;
  if (bytes.size() - 12 < payload)
    throw InvalidInput("truncated .flo file: " + std::to_string(bytes.size() - 12) + " bytes of data, " +
                           std::to_string(w) + "x" + std::to_string(h) + " needs " + std::to_string(payload),
                       subject);
  if (bytes.size() - 12 > payload)
    throw InvalidInput("corrupt .flo file: " + std::to_string(bytes.size() - 12 - payload) + " bytes after the data",
                       subject);
  cv::Mat flow(h, w, CV_32FC2);
  std::memcpy(flow.data, bytes.data() + 12, payload);
  return flow;
}

cv::Mat readFlo(const fs::path& path) { return decodeFlo(detail::readInputFile(path), path.string()); }

std::string encodeFlo(const cv::Mat& flow_in) {
  checkFlow(flow_in, "flow");
  cv::Mat flow;
  flow_in.convertTo(flow, CV_32F);
  if (!flow.isContinuous()) flow = flow.clone();
  std::string out(12 + flow.total() * 8, '\0');
  const std::int32_t w = flow.cols, h = flow.rows;
  std::memcpy(out.data(), &kMagic, 4);
  std::memcpy(out.data() + 4, &w, 4);
  std::memcpy(out.data() + 8, &h, 4);
  std::memcpy(out.data() + 12, flow.data, flow.total() * 8);
  return out;
}

void writeFlo(const fs::path& path, const cv::Mat& flow) { writeFileAtomic(path, encodeFlo(flow)); }

void writeFlowExr(const fs::path& path, const cv::Mat& flow) {
  checkFlow(flow, "flow");
  writeExr(path, flow, {"u", "v"});
}

cv::Mat readFlowExr(const fs::path& path) {
  ExrImage img = readExr(path);
  if (img.channelIndex("u") < 0 || img.channelIndex("v") < 0)
    throw InvalidInput("a flow EXR has channels u and v", path.string());
  cv::Mat flow;
  cv::merge(std::vector<cv::Mat>{img.channel("u"), img.channel("v")}, flow);
  return flow;
}

}  // namespace retex::io
