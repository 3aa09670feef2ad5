// Dense flow (lib/video/flow.h): EPE and wall time of retex's refinement (DIS-initialised and
// zero-initialised) against OpenCV's DIS (ultrafast, fast, medium), Farneback and
// cv::VariationalRefinement (on a DIS-fast field), all with cv::setNumThreads(2), in one run.
// Cases: synthetic exact-warp pairs of a real photo (tests/video/synthetic_flow.h: gain 1.03,
// offset +2, noise sigma 2 on both frames, seed 1) at 1024x436 (max |f| 9 and 30 px) and
// 1920x1080 (9 px); the Middlebury aloe stereo pair (flow L->R = -disparity, GT 0 excluded).
//   retex-bench --filter flow --sizes 1 --reps 5 --twin-reps 1
// RETEX_FLOW_OPTIONS="warps=3,alpha=8,..." overrides retex's FlowOptions fields and
// RETEX_FLOW_METHODS=retex,dis_medium runs only those methods (parameter studies).
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "bench.h"
#include "video/flow.h"
#include "video/synthetic_flow.h"

namespace retex::bench {

namespace {

namespace fs = std::filesystem;

fs::path dataDir() {
  if (const char* d = std::getenv("RETEX_DATA_DIR")) return d;
  return fs::path(RETEX_BENCH_SOURCE_DIR) / ".." / "shared" / "data";
}

video::FlowOptions tunedOptions() {
  video::FlowOptions o;
  const char* env = std::getenv("RETEX_FLOW_OPTIONS");
  if (!env) return o;
  std::stringstream ss(env);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = item.substr(0, eq);
    const double v = std::stod(item.substr(eq + 1));
    if (k == "init") o.init = static_cast<video::FlowInit>(int(v));
    else if (k == "dis_preset") o.dis_preset = int(v);
    else if (k == "levels") o.levels = int(v);
    else if (k == "large_flow") o.large_flow = float(v);
    else if (k == "large_dis_preset") o.large_dis_preset = int(v);
    else if (k == "min_size") o.min_size = int(v);
    else if (k == "warps") o.warps = int(v);
    else if (k == "fixed_point") o.fixed_point = int(v);
    else if (k == "sor_iterations") o.sor_iterations = int(v);
    else if (k == "fine_sor_iterations") o.fine_sor_iterations = int(v);
    else if (k == "coarse_factor") o.coarse_factor = int(v);
    else if (k == "omega") o.omega = float(v);
    else if (k == "solver") o.solver = int(v);
    else if (k == "jacobi_omega") o.jacobi_omega = float(v);
    else if (k == "alpha") o.alpha = float(v);
    else if (k == "delta") o.delta = float(v);
    else if (k == "gamma") o.gamma = float(v);
    else if (k == "epsilon") o.epsilon = float(v);
    else if (k == "epsilon_smooth") o.epsilon_smooth = float(v);
    else if (k == "edge_k") o.edge_k = float(v);
    else if (k == "presmooth_sigma") o.presmooth_sigma = float(v);
    else if (k == "normalize_sigma") o.normalize_sigma = float(v);
  }
  o.check();
  return o;
}

struct Method {
  std::string name;
  std::function<cv::Mat(const cv::Mat&, const cv::Mat&)> run;  // BGR 8-bit frames -> CV_32FC2
  bool slow = false;                                          // timed with twin_reps
};

cv::Mat grey8(const cv::Mat& bgr) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  return g;
}

std::vector<Method> methods(cl::Context& ctx) {
  const video::FlowOptions tuned = tunedOptions();
  video::FlowOptions zero = tuned;
  zero.init = video::FlowInit::Zero;
  zero.levels = 0;
  std::vector<Method> m;
  m.push_back({"retex", [&ctx, tuned](const cv::Mat& a, const cv::Mat& b) { return video::flow(ctx, a, b, tuned); }});
  m.push_back({"retex_zero_init",
               [&ctx, zero](const cv::Mat& a, const cv::Mat& b) { return video::flow(ctx, a, b, zero); }});
  for (auto [name, preset] : {std::pair{"dis_ultrafast", 0}, std::pair{"dis_fast", 1}, std::pair{"dis_medium", 2}})
    m.push_back({name, [preset = preset](const cv::Mat& a, const cv::Mat& b) {
                   cv::Mat f;
                   cv::DISOpticalFlow::create(preset)->calc(grey8(a), grey8(b), f);
                   return f;
                 }});
  m.push_back({"farneback",
               [](const cv::Mat& a, const cv::Mat& b) {
                 cv::Mat f;
                 cv::calcOpticalFlowFarneback(grey8(a), grey8(b), f, 0.5, 5, 15, 3, 5, 1.2, 0);
                 return f;
               },
               true});
  m.push_back({"dis_fast+variational_refinement",
               [](const cv::Mat& a, const cv::Mat& b) {
                 cv::Mat ga = grey8(a), gb = grey8(b), f;
                 cv::DISOpticalFlow::create(1)->calc(ga, gb, f);
                 cv::VariationalRefinement::create()->calc(ga, gb, f);
                 return f;
               },
               true});
  return m;
}

double wallMs(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

nlohmann::json evaluate(cl::Context& ctx, const std::string& name, const cv::Mat& f0, const cv::Mat& f1,
                        const cv::Mat& truth, const cv::Mat& valid, const BenchConfig& cfg, bool twin) {
  const int threads = cv::getNumThreads();
  cv::setNumThreads(2);
  nlohmann::json j = record(name, f0.cols, f0.rows, 3, ctx, 0, 0, 0, 0);
  j.erase("twin_over_kernel");
  std::size_t count = 0;
  test::endPointError(truth, truth, valid, &count);
  j["evaluated_pixels"] = count;
  nlohmann::json res;
  const char* only = std::getenv("RETEX_FLOW_METHODS");  // comma-separated subset (parameter studies)
  for (const Method& m : methods(ctx)) {
    if (only && ("," + std::string(only) + ",").find("," + m.name + ",") == std::string::npos) continue;
    cv::Mat f = m.run(f0, f1);  // warm-up (program build, allocations)
    const double ms = medianMs(m.slow ? cfg.twin_reps : cfg.reps, [&] { f = m.run(f0, f1); });
    res[m.name] = {{"epe", test::endPointError(f, truth, valid)}, {"ms", ms}};
    if (const char* dump = std::getenv("RETEX_FLOW_DUMP")) {  // error map (x10 grey levels per px), diagnostics
      cv::Mat err(f.size(), CV_8UC1);
      for (int y = 0; y < f.rows; ++y)
        for (int x = 0; x < f.cols; ++x)
          err.at<uchar>(y, x) = cv::saturate_cast<uchar>(100.0 * cv::norm(f.at<cv::Vec2f>(y, x) - truth.at<cv::Vec2f>(y, x)));
      cv::imwrite(std::string(dump) + "/" + name + "_" + m.name + "_err.png", err);
      cv::imwrite(std::string(dump) + "/" + name + "_frame0.png", f0);
    }
  }
  j["methods"] = res;
  if (res.contains("retex")) j["kernel_ms"] = res["retex"]["ms"];
  if (res.contains("dis_medium")) j["opencv_ms"] = res["dis_medium"]["ms"];
  if (res.contains("retex") && res.contains("dis_medium")) {
    j["retex_over_dis_medium_time_sequential"] = double(res["retex"]["ms"]) / double(res["dis_medium"]["ms"]);
    // The goal is a ratio of two wall times on a machine whose speed drifts between runs (a
    // shared VM: DIS medium alone varies 1.7x between idle runs a minute apart), so the ratio
    // is measured on interleaved pairs (retex, DIS medium, retex, ...; alternating which goes
    // first) and reported as the median of the per-pair ratios.
    const std::vector<Method> all = methods(ctx);
    const Method* mr = nullptr;
    const Method* md = nullptr;
    for (const Method& m : all) {
      if (m.name == "retex") mr = &m;
      if (m.name == "dis_medium") md = &m;
    }
    std::vector<double> ratios, rt, dt;
    const int pairs = std::max(cfg.reps, 1) * 2;
    for (int i = 0; i < pairs; ++i) {
      double a = 0.0, b = 0.0;
      if (i % 2 == 0) {
        a = wallMs([&] { mr->run(f0, f1); });
        b = wallMs([&] { md->run(f0, f1); });
      } else {
        b = wallMs([&] { md->run(f0, f1); });
        a = wallMs([&] { mr->run(f0, f1); });
      }
      ratios.push_back(a / b);
      rt.push_back(a);
      dt.push_back(b);
    }
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    j["paired_runs"] = pairs;
    j["paired_retex_ms"] = median(rt);
    j["paired_dis_medium_ms"] = median(dt);
    j["paired_ratio_max"] = *std::max_element(ratios.begin(), ratios.end());
    j["retex_over_dis_medium_time"] = median(ratios);
  }
  if (twin && !only) {
    const video::FlowOptions o = tunedOptions();
    cv::Mat t;
    const double tms = wallMs([&] { t = ref::flow(f0, f1, o); });
    j["twin_ms"] = tms;
    j["twin_over_kernel"] = tms / double(res["retex"]["ms"]);
    j["twin_epe"] = test::endPointError(t, truth, valid);
  }
  cv::setNumThreads(threads);
  return j;
}

nlohmann::json synthCase(cl::Context& ctx, const std::string& name, cv::Size size, float max_flow,
                         const BenchConfig& cfg) {
  const fs::path photo = dataDir() / "photos" / (std::getenv("RETEX_FLOW_PHOTO") ? std::getenv("RETEX_FLOW_PHOTO") : "opencv_building.jpg");
  cv::Mat img = cv::imread(photo.string(), cv::IMREAD_COLOR);
  if (img.empty()) {
    std::cerr << "skipped " << name << ": " << photo << " not found\n";
    return nullptr;
  }
  test::SyntheticFlowOptions so;
  so.size = size;
  so.max_flow = max_flow;
  so.seed = 1;
  const auto p = test::makeSyntheticFlowPair(img, so);
  nlohmann::json j = evaluate(ctx, name, p.frame0, p.frame1, p.truth, p.valid, cfg, size.width <= 1024);
  j["max_flow"] = max_flow;
  j["source"] = photo.filename().string();
  return j;
}

nlohmann::json aloeCase(cl::Context& ctx, const BenchConfig& cfg) {
  const fs::path dir = dataDir() / "flow";
  cv::Mat l = cv::imread((dir / "opencv_aloeL.jpg").string(), cv::IMREAD_COLOR);
  cv::Mat r = cv::imread((dir / "opencv_aloeR.jpg").string(), cv::IMREAD_COLOR);
  cv::Mat gt = cv::imread((dir / "opencv_aloeGT.png").string(), cv::IMREAD_GRAYSCALE);
  if (l.empty() || r.empty() || gt.empty()) {
    std::cerr << "skipped flow_aloe: " << dir << "/opencv_aloe* not found\n";
    return nullptr;
  }
  // The GT is at the images' size (1282x1110) with 1 grey level = 1 px of disparity
  // (checked below: the median photometric error of L(x) vs R(x - s*d) is smallest at s = 1).
  cv::Mat truth(gt.size(), CV_32FC2), valid(gt.size(), CV_8UC1);
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      const float d = gt.at<uchar>(y, x);
      truth.at<cv::Vec2f>(y, x) = {-d, 0.0f};
      valid.at<uchar>(y, x) = d > 0 ? 255 : 0;
    }
  nlohmann::json scale;
  cv::Mat gl = grey8(l), gr = grey8(r);
  for (double s : {0.5, 1.0, 2.0}) {
    double sum = 0;
    std::size_t n = 0;
    for (int y = 0; y < gt.rows; y += 3)
      for (int x = 0; x < gt.cols; x += 3) {
        const int d = gt.at<uchar>(y, x);
        const int xr = x - int(std::lround(s * d));
        if (d == 0 || xr < 0) continue;
        sum += std::abs(int(gl.at<uchar>(y, x)) - int(gr.at<uchar>(y, xr)));
        ++n;
      }
    scale[std::to_string(s)] = n ? sum / double(n) : 0.0;
  }
  nlohmann::json j = evaluate(ctx, "flow_aloe_stereo", l, r, truth, valid, cfg, false);
  j["gt_scale_mean_abs_photometric_error"] = scale;
  return j;
}

}  // namespace

std::vector<Case> flowCases() {
  return {
      {"flow_synth_1024x436_9px",
       [](cl::Context& ctx, int, const BenchConfig& cfg) {
         return synthCase(ctx, "flow_synth_1024x436_9px", {1024, 436}, 9.0f, cfg);
       }},
      {"flow_synth_1024x436_30px",
       [](cl::Context& ctx, int, const BenchConfig& cfg) {
         return synthCase(ctx, "flow_synth_1024x436_30px", {1024, 436}, 30.0f, cfg);
       }},
      {"flow_synth_1920x1080_9px",
       [](cl::Context& ctx, int, const BenchConfig& cfg) {
         return synthCase(ctx, "flow_synth_1920x1080_9px", {1920, 1080}, 9.0f, cfg);
       }},
      {"flow_aloe_stereo", [](cl::Context& ctx, int, const BenchConfig& cfg) { return aloeCase(ctx, cfg); }},
  };
}

}  // namespace retex::bench
