// Benchmarks for texture optimization and completion (lib/synth/vote, optimize, inpaint):
//   em_vote          voting kernel vs its twin (n² target, 7x7 patches, 3 channels)
//   em_step          one EM step (PatchMatch 1 iteration + vote) kernel vs twin at min(n, 192)²
//   optimize         512² from a 256² exemplar, whole synthesizeTexture() call (n is ignored)
//   inpaint          1024² with a 20% hole, whole inpaint() call and its twin ref::inpaint, beside cv::inpaint (Telea) and
//                    cv::xphoto::inpaint (shift-map), each with PSNR / coherence / sharpness (n ignored)
//   optimize_quality 2x upscales of the real textures (short side 128), mean BDS and time (n ignored)
//   inpaint_quality  real images and textures (longer side 192) with square and blob holes:
//                    retex vs Telea vs shift-map figures (n ignored)
//   guided           384² two-region guided synthesis from a 384x192 source of two real textures:
//                    time, region fidelity, per-region BDS (n ignored)
//   inpaint_demo     retex demo's chair completion (issue 20 item 1): PSNR, far-colour share, dark IoU, seeds 1-8, Telea
//   synth_regular    regular shared textures (detectPeriod): quilt / optimize tiling share and period kept (issue 20 item 4)
// Run the fixed-size cases with --sizes 512 (they ignore n).
#include <chrono>
#include <ctime>
#include <cstdlib>
#include <filesystem>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/xphoto.hpp>

#include "bench.h"
#include "io/image.h"
#include "synth/inpaint.h"
#include "synth/metrics.h"
#include "synth/optimize.h"
#include "synth/period.h"
#include "synth/quilt.h"
#include "synth/inpaint_demo_case.h"  // tests/synth/inpaint_demo_case.h
#include "synth/synth_support.h"  // tests/synth/synth_support.h
#include "synth/vote.h"

namespace retex::bench {

namespace {

namespace fs = std::filesystem;

fs::path dataDir() { return fs::path(RETEX_BENCH_SOURCE_DIR).parent_path() / "shared" / "data"; }

double wallMs(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

NnfMat randomField(cv::Size target, cv::Size s, int p, std::uint64_t seed) {
  cv::RNG rng(seed);
  const int r = p / 2;
  NnfMat f;
  f.match.create(target, CV_32SC2);
  f.distance.create(target, CV_32FC1);
  for (int y = 0; y < target.height; ++y)
    for (int x = 0; x < target.width; ++x) {
      f.match.at<cv::Vec2i>(y, x) = {rng.uniform(r, s.width - r), rng.uniform(r, s.height - r)};
      f.distance.at<float>(y, x) = rng.uniform(0.0f, 20000.0f);
    }
  return f;
}

cv::Mat blobMask(cv::Size size, cv::Rect area, std::uint64_t seed) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  cv::RNG rng(seed);
  const int rmax = std::max(2, std::min(area.width, area.height) / 3);
  for (int i = 0; i < 7; ++i) {
    const cv::Point c(area.x + rng.uniform(rmax / 2, std::max(rmax / 2 + 1, area.width - rmax / 2)),
                      area.y + rng.uniform(rmax / 2, std::max(rmax / 2 + 1, area.height - rmax / 2)));
    cv::circle(m, c, rng.uniform(rmax / 2, rmax + 1), cv::Scalar(255), cv::FILLED);
  }
  return m;
}

// retex's completion options for the inpaint cases: the defaults, changed by
// RETEX_BENCH_INPAINT_OPTS=name=value,... (parameter studies only; see bench/README.md).
InpaintOptions benchInpaintOptions() {
  InpaintOptions o;
  const char* env = std::getenv("RETEX_BENCH_INPAINT_OPTS");
  if (!env) return o;
  std::string rest = env;
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string kv = rest.substr(0, comma);
    rest = comma == std::string::npos ? "" : rest.substr(comma + 1);
    const std::size_t eq = kv.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = kv.substr(0, eq);
    const double v = std::atof(kv.substr(eq + 1).c_str());
    if (k == "source_region") o.source_region = v != 0;
    else if (k == "region_clusters") o.region_clusters = int(v);
    else if (k == "periodic_start") o.periodic_start = v != 0;
    else if (k == "anneal") o.anneal = v != 0;
    else if (k == "relabel_labels") o.relabel_labels = int(v);
    else if (k == "relabel_lambda") o.relabel_lambda = float(v);
    else if (k == "relabel_band") o.relabel_band = int(v);
    else if (k == "relabel_cycles") o.relabel_cycles = int(v);
    else if (k == "min_coarse_depth") o.min_coarse_depth = float(v);
    else if (k == "patch_size") o.patch_size = int(v);
    else if (k == "levels") o.levels = int(v);
    else if (k == "fine_weight_percentile") o.fine_weight_percentile = float(v);
    else if (k == "weight_percentile") o.weight_percentile = float(v);
    else throw std::runtime_error("RETEX_BENCH_INPAINT_OPTS: unknown option " + k);
  }
  return o;
}

// The three completions of one image/mask: retex, Telea (radius 3), shift-map.
// The 1024² completion case of `inpaint` and `inpaint_speed`: the plank photo area-resized
// (a generated texture without the shared data) and a centred 458² square hole (20.0%).
struct PlankHole {
  cv::Mat image, mask;
  bool from_photo = false;
};
PlankHole plankHole() {
  PlankHole c;
  const fs::path photo = dataDir() / "photos" / "mate_wood_plank.jpg";
  io::ImageReadOptions ro;
  ro.channels = 3;
  c.from_photo = fs::exists(photo);
  if (c.from_photo)
    cv::resize(io::readImage(photo, ro), c.image, {1024, 1024}, 0, 0, cv::INTER_AREA);
  else
    c.image = test::generatedTexture({1024, 1024}, 5);
  c.mask = cv::Mat::zeros(c.image.size(), CV_8UC1);
  c.mask(cv::Rect(282, 282, 458, 458)).setTo(255);  // 458² = 20.0% of 1024²
  return c;
}

struct Compared {
  cv::Mat retex, telea, shiftmap;
  double retex_ms = 0, telea_ms = 0, shiftmap_ms = 0;
};

Compared complete(cl::Context& ctx, const cv::Mat& img, const cv::Mat& mask, bool with_shiftmap) {
  Compared c;
  const InpaintOptions o = benchInpaintOptions();
  c.retex_ms = wallMs([&] { c.retex = inpaint(ctx, img, mask, o, 1).image; });
  cv::Mat u8, out;
  img.convertTo(u8, CV_8UC3, 255.0);
  c.telea_ms = wallMs([&] { cv::inpaint(u8, mask, out, 3, cv::INPAINT_TELEA); });
  out.convertTo(c.telea, CV_32FC3, 1.0 / 255.0);
  if (with_shiftmap) {
    // Shift-map wants Lab and a mask of the *valid* pixels.
    cv::Mat lab, valid = mask == 0, res, rgb;
    cv::cvtColor(img, lab, cv::COLOR_RGB2Lab);
    c.shiftmap_ms = wallMs([&] { cv::xphoto::inpaint(lab, valid, res, cv::xphoto::INPAINT_SHIFTMAP); });
    cv::cvtColor(res, rgb, cv::COLOR_Lab2RGB);
    c.shiftmap = rgb;
  }
  return c;
}

nlohmann::json qualityJson(const InpaintQuality& q) {
  return {{"psnr", q.psnr},
          {"coherence", q.coherence},
          {"coherence_seam", q.coherence_seam},
          {"coherence_interior", q.coherence_interior},
          {"sharpness", q.sharpness},
          {"known_unchanged", q.known_unchanged}};
}

}  // namespace

std::vector<Case> emCases() {
  std::vector<Case> cases;
  cases.push_back({"em_vote", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const cv::Mat src = test::randomImage({256, 256}, 3, 1);
                     const NnfMat f = randomField({n, n}, src.size(), 7, 2);
                     const cl::DeviceImage ds = cl::DeviceImage::upload(ctx, src);
                     const Nnf df = Nnf::upload(ctx, f);
                     VoteOptions o;
                     (void)vote(ds, df, o);
                     ctx.finish();
                     const double km = medianMs(cfg.reps, [&] {
                       (void)vote(ds, df, o);
                       ctx.finish();
                     });
                     const int t = std::min(n, 512);
                     const NnfMat ft = randomField({t, t}, src.size(), 7, 2);
                     const double tm = medianMs(cfg.twin_reps, [&] { (void)ref::vote(src, ft, o); }) * double(n) * n / (double(t) * t);
                     // Reads per pixel: 49 matches + weights and 49 source pixels; one write.
                     const double bytes = double(n) * n * (49.0 * (8 + 4 + 12) + 12);
                     auto j = record("em_vote", n, n, 3, ctx, km, tm, 0, bytes);
                     j["timing"] = "kernel_ms: wall time of vote() (weights + vote launches), device finished";
                     j["twin_size"] = t;
                     return j;
                   }});
  cases.push_back({"em_step", [](cl::Context& ctx, int n, const BenchConfig& cfg) {
                     const int t = std::min(n, 192);
                     const cv::Mat tex = test::generatedTexture({2 * t, t}, 3);
                     const cv::Mat src = tex(cv::Rect(0, 0, t, t)).clone(), tgt = tex(cv::Rect(t, 0, t, t)).clone();
                     PatchMatchOptions pm;
                     pm.iterations = 1;
                     pm.max_jump = 4;
                     VoteOptions vo;
                     const cl::DeviceImage ds = cl::DeviceImage::upload(ctx, src), dt = cl::DeviceImage::upload(ctx, tgt);
                     auto step = [&] {
                       Rng rng(1);
                       const Nnf f = patchmatch(ds, dt, pm, rng);
                       (void)vote(ds, f, vo);
                       ctx.finish();
                     };
                     step();
                     const double km = medianMs(std::min(cfg.reps, 5), step);
                     const double tm = medianMs(cfg.twin_reps, [&] {
                       Rng rng(1);
                       const NnfMat f = ref::patchmatch(src, tgt, pm, rng);
                       (void)ref::vote(src, f, vo);
                     });
                     auto j = record("em_step", t, t, 3, ctx, km, tm, 0, 0);
                     j["timing"] = "one EM step: patchmatch (1 iteration, jumps 4,2,1) + vote, kernel vs twin at the same size";
                     return j;
                   }});
  cases.push_back({"optimize", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     cv::Mat ex;
                     std::string name = "generated";
                     const fs::path stone = dataDir() / "textures" / "gimp_stone33.png";
                     if (fs::exists(stone)) {
                       io::ImageReadOptions ro;
                       ro.channels = 3;
                       cv::resize(io::readImage(stone, ro), ex, {256, 256}, 0, 0, cv::INTER_AREA);
                       name = "gimp_stone33.png at 256x256";
                     } else {
                       ex = test::generatedTexture({256, 256}, 4);
                     }
                     (void)synthesizeTexture(ctx, ex, {512, 512}, {}, 1);  // kernel cache
                     OptimizeResult r;
                     const std::clock_t c0 = std::clock();
                     const int reps = std::min(cfg.reps, 3);
                     const double km = medianMs(reps, [&] { r = synthesizeTexture(ctx, ex, {512, 512}, {}, 1); });
                     const double cpu = 1000.0 * double(std::clock() - c0) / CLOCKS_PER_SEC / reps;
                     const BdsResult b = bidirectionalSimilarity(ctx, r.image, ex);
                     // the twin: the same driver on the host twins (ref::synthesizeTexture, one thread)
                     OptimizeResult rt;
                     const double tm = medianMs(cfg.twin_reps, [&] { rt = ref::synthesizeTexture(ex, {512, 512}, {}, 1); });
                     auto j = record("optimize", 512, 512, 3, ctx, km, tm, 0, 0);
                     if (cfg.twin_reps > 0) {
                       cv::Mat d;
                       cv::absdiff(r.image, rt.image, d);
                       j["twin_mean_abs_diff"] = cv::mean(d.reshape(1))[0];
                     }
                     j["exemplar"] = name;
                     j["kernel_cpu_ms"] = cpu;
                     j["levels"] = r.scales.size();
                     j["bds"] = b.bds;
                     j["coherence"] = b.coherence;
                     j["completeness"] = b.completeness;
                     j["tiling_share"] = b.tiling_share;
                     j["timing"] = "kernel_ms: whole synthesizeTexture() call; twin_ms: ref::synthesizeTexture, the same driver on the host twins";
                     return j;
                   }});
  cases.push_back({"inpaint", [](cl::Context& ctx, int, const BenchConfig&) {
                     const PlankHole ph = plankHole();
                     const cv::Mat &img = ph.image, &mask = ph.mask;
                     (void)inpaint(ctx, img(cv::Rect(0, 0, 256, 256)).clone(), mask(cv::Rect(200, 200, 256, 256)).clone(), {}, 1);
                     const Compared c = complete(ctx, img, mask, true);
                     // The whole-pipeline twin (ref::inpaint: the same driver on the host twins,
                     // one thread; several minutes at this size). RETEX_BENCH_INPAINT_TWIN=0 skips it.
                     const char* twin_env = std::getenv("RETEX_BENCH_INPAINT_TWIN");
                     const bool twin = !(twin_env && std::string(twin_env) == "0");
                     cv::Mat twin_image;
                     const double twin_ms = twin ? wallMs([&] { twin_image = ref::inpaint(img, mask, {}, 1).image; }) : 0.0;
                     auto j = record("inpaint", 1024, 1024, 3, ctx, c.retex_ms, twin_ms, c.telea_ms, 0);
                     if (twin) {
                       cv::Mat d;
                       cv::absdiff(twin_image, c.retex, d);
                       j["twin_mean_abs_diff"] = cv::mean(d.reshape(1))[0];
                     } else {
                       j.erase("twin_ms");
                       j.erase("twin_over_kernel");
                     }
                     j["image"] = ph.from_photo ? "mate_wood_plank.jpg at 1024x1024" : "generated";
                     j["hole_share"] = double(cv::countNonZero(mask)) / double(mask.total());
                     j["telea_ms"] = c.telea_ms;
                     j["shiftmap_ms"] = c.shiftmap_ms;
                     j["retex"] = qualityJson(inpaintQuality(ctx, c.retex, img, mask));
                     j["telea"] = qualityJson(inpaintQuality(ctx, c.telea, img, mask));
                     j["shiftmap"] = qualityJson(inpaintQuality(ctx, c.shiftmap, img, mask));
                     j["timing"] = "kernel_ms: whole inpaint() call; twin_ms: ref::inpaint, the same driver on the host twins; opencv_ms: cv::inpaint Telea r=3 (8-bit); shiftmap_ms: cv::xphoto::inpaint SHIFTMAP (Lab float)";
                     return j;
                   }});
  cases.push_back({"inpaint_speed", [](cl::Context& ctx, int, const BenchConfig& cfg) {
                     // Issue 20 item 5: the `inpaint` case's 1024² plank and 458² square hole (20.0%),
                     // retex only (no shift-map, no twin): in-process wall and process CPU time of
                     // inpaint() (after a small warm-up call that compiles the kernels) and the
                     // quality figures. RETEX_BENCH_INPAINT_DUMP=dir writes plank1024.png and
                     // plank_mask.png for the whole-process run (`retex inpaint`, bench/README.md).
                     const PlankHole ph = plankHole();
                     const cv::Mat &img = ph.image, &mask = ph.mask;
                     if (const char* dump = std::getenv("RETEX_BENCH_INPAINT_DUMP")) {
                       fs::create_directories(dump);
                       cv::Mat u8;
                       img.convertTo(u8, CV_8UC3, 255.0);
                       io::writeImage(fs::path(dump) / "plank1024.png", u8);
                       io::writeImage(fs::path(dump) / "plank_mask.png", mask);
                     }
                     const InpaintOptions o = benchInpaintOptions();
                     (void)inpaint(ctx, img(cv::Rect(0, 0, 256, 256)).clone(), mask(cv::Rect(200, 200, 256, 256)).clone(), o, 1);
                     double load[3] = {0, 0, 0};
                     if (getloadavg(load, 3) < 1) load[0] = -1;
                     InpaintResult r;
                     std::vector<double> wall, cpu;
                     for (int k = 0; k < std::max(1, std::min(cfg.reps, 3)); ++k) {
                       const std::clock_t c0 = std::clock();
                       wall.push_back(wallMs([&] { r = inpaint(ctx, img, mask, o, 1); }));
                       cpu.push_back(1000.0 * double(std::clock() - c0) / CLOCKS_PER_SEC);
                     }
                     double load_after[3] = {0, 0, 0};
                     if (getloadavg(load_after, 3) < 1) load_after[0] = -1;
                     std::sort(wall.begin(), wall.end());
                     std::sort(cpu.begin(), cpu.end());
                     auto j = record("inpaint_speed", 1024, 1024, 3, ctx, wall[wall.size() / 2], 0, 0, 0);
                     j.erase("twin_ms");
                     j.erase("twin_over_kernel");
                     j["image"] = ph.from_photo ? "mate_wood_plank.jpg at 1024x1024" : "generated";
                     j["hole_share"] = double(cv::countNonZero(mask)) / double(mask.total());
                     j["wall_ms_runs"] = wall;
                     j["process_cpu_ms_runs"] = cpu;
                     j["load_average_1min_before_after"] = {load[0], load_after[0]};
                     j["retex"] = qualityJson(inpaintQuality(ctx, r.image, img, mask));
                     j["goal"] = "1024^2 with a 20% hole in <= 10 s whole process (retex inpaint, bench/README.md)";
                     j["timing"] = "kernel_ms: median wall time of whole inpaint() calls in process; process_cpu_ms: all threads";
                     return j;
                   }});
  cases.push_back({"optimize_quality", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j{{"name", "optimize_quality"}};
                     if (!fs::exists(dataDir() / "textures")) return j;
                     const auto tex = test::realTextures(dataDir(), 128);
                     (void)synthesizeTexture(ctx, tex[0].second, {64, 64}, {}, 1);
                     double bds = 0, ms = 0, share = 0;
                     nlohmann::json per = nlohmann::json::array();
                     for (const auto& [name, t] : tex) {
                       OptimizeResult r;
                       const double m = wallMs([&] { r = synthesizeTexture(ctx, t, {2 * t.cols, 2 * t.rows}, {}, 1); });
                       const BdsResult b = bidirectionalSimilarity(ctx, r.image, t);
                       per.push_back({{"texture", name}, {"bds", b.bds}, {"ms", m}, {"tiling_share", b.tiling_share}});
                       bds += b.bds;
                       ms += m;
                       share = std::max(share, b.tiling_share);
                     }
                     j["textures"] = tex.size();
                     j["mean_bds"] = bds / double(tex.size());
                     j["mean_ms"] = ms / double(tex.size());
                     j["max_tiling_share"] = share;
                     j["per_texture"] = per;
                     j["device"] = ctx.info().name;
                     return j;
                   }});
  cases.push_back({"synth_regular", [](cl::Context& ctx, int, const BenchConfig&) {
                     // Issue 20 item 4: the textures of ../shared/data/textures that detectPeriod
                     // finds regular (as stored or RETEX_BENCH_REGULAR_SIDE, crop <= 320²), quilted
                     // and optimized to 2x with the defaults, and quilted with the period-aware
                     // block (period_block = true): tiling share, and the output's lattice
                     // against the exemplar's (largest relative error of the two basis lengths;
                     // 1 when the output is not found regular).
                     nlohmann::json j{{"name", "synth_regular"}};
                     if (!fs::exists(dataDir() / "textures")) return j;
                     nlohmann::json per = nlohmann::json::array();
                     auto lengths = [](const PeriodEstimate& e) {
                       double a = cv::norm(e.t1), b = cv::norm(e.t2);
                       return std::pair<double, double>{std::min(a, b), std::max(a, b)};
                     };
                     auto periodError = [&](const PeriodEstimate& ex, const cv::Mat& out) {
                       const PeriodEstimate e = detectPeriod(out);
                       if (!e.periodic) return 1.0;
                       const auto [a0, b0] = lengths(ex);
                       const auto [a1, b1] = lengths(e);
                       return std::max(std::abs(a1 / a0 - 1), std::abs(b1 / b0 - 1));
                     };
                     // RETEX_BENCH_REGULAR_SIDE: short side the textures are scaled to (default 0 =
                     // as stored), then cropped to at most 320² from the top left.
                     const char* side_env = std::getenv("RETEX_BENCH_REGULAR_SIDE");
                     const int side = side_env ? std::atoi(side_env) : 0;
                     std::vector<std::pair<std::string, cv::Mat>> textures;
                     if (side > 0) {
                       textures = test::realTextures(dataDir(), side);
                     } else {
                       std::vector<fs::path> files;
                       for (const auto& e : fs::directory_iterator(dataDir() / "textures"))
                         if (e.path().extension() == ".png" || e.path().extension() == ".jpg") files.push_back(e.path());
                       std::sort(files.begin(), files.end());
                       io::ImageReadOptions ro;
                       ro.channels = 3;
                       for (const auto& f : files) textures.emplace_back(f.filename().string(), io::readImage(f, ro));
                     }
                     j["short_side"] = side;
                     for (auto [name, t] : textures) {
                       t = t(cv::Rect(0, 0, std::min(t.cols, 320), std::min(t.rows, 320))).clone();
                       const PeriodEstimate e = detectPeriod(t);
                       nlohmann::json pc{{"texture", name}, {"periodic", e.periodic}, {"width", t.cols}, {"height", t.rows}};
                       if (e.periodic) {
                         pc["t1"] = {e.t1[0], e.t1[1]};
                         pc["t2"] = {e.t2[0], e.t2[1]};
                         pc["rho"] = {e.rho1, e.rho2};
                         pc["extent"] = e.extent();
                         const cv::Size out_size(2 * t.cols, 2 * t.rows);
                         for (int variant = 0; variant < 2; ++variant) {
                           QuiltOptions qo;
                           qo.period_block = variant == 0;
                           const QuiltResult q = quilt(ctx, t, out_size, qo);
                           const char* key = variant == 0 ? "quilt_period_block" : "quilt";
                           pc[key] = {{"block", q.geometry.block},
                                      {"tiling_share", q.tilingShare(t.size())},
                                      {"period_error", periodError(e, q.image)},
                                      {"bds", bidirectionalSimilarity(ctx, q.image, t).bds}};
                         }
                         const OptimizeResult r = synthesizeTexture(ctx, t, out_size, {}, 1);
                         const BdsResult b = bidirectionalSimilarity(ctx, r.image, t);
                         pc["optimize"] = {{"tiling_share", b.tiling_share}, {"period_error", periodError(e, r.image)}, {"bds", b.bds}};
                       }
                       per.push_back(pc);
                     }
                     j["per_texture"] = per;
                     return j;
                   }});
  cases.push_back({"inpaint_demo", [](cl::Context& ctx, int, const BenchConfig&) {
                     // retex demo's completion (issue 20 item 1): the bundled chair, its magenta
                     // ellipse; PSNR, the share of fill colours the hole's surroundings lack, the
                     // dark (diamond) pixels' overlap with the original; Telea beside.
                     const cv::Mat img = test::demoPhoto(fs::path(RETEX_BENCH_SOURCE_DIR));
                     const cv::Mat hole = test::demoHole(img.size());
                     (void)inpaint(ctx, img, hole, benchInpaintOptions(), 1);  // kernel cache
                     const Compared c = complete(ctx, img, hole, false);
                     nlohmann::json j{{"name", "inpaint_demo"}, {"retex_ms", c.retex_ms}};
                     // The figures vary with the seed on this small hole: seeds 1..8 as well.
                     nlohmann::json seeds = nlohmann::json::array();
                     double sum_psnr = 0, min_psnr = 99, max_far = 0, sum_iou = 0;
                     for (std::uint64_t seed = 1; seed <= 8; ++seed) {
                       const cv::Mat r = inpaint(ctx, img, hole, benchInpaintOptions(), seed).image;
                       const test::DemoFillFigures f = test::demoFillFigures(r, img, hole);
                       seeds.push_back({{"seed", seed}, {"psnr", f.psnr}, {"far_share", f.far_share}, {"dark_iou", f.dark_iou}});
                       sum_psnr += f.psnr;
                       min_psnr = std::min(min_psnr, f.psnr);
                       max_far = std::max(max_far, f.far_share);
                       sum_iou += f.dark_iou;
                     }
                     j["seeds"] = seeds;
                     j["seeds_mean_psnr"] = sum_psnr / 8;
                     j["seeds_min_psnr"] = min_psnr;
                     j["seeds_max_far_share"] = max_far;
                     j["seeds_mean_dark_iou"] = sum_iou / 8;
                     const cv::Mat* outs[2] = {&c.retex, &c.telea};
                     for (int m = 0; m < 2; ++m) {
                       const test::DemoFillFigures f = test::demoFillFigures(*outs[m], img, hole);
                       const InpaintQuality q = inpaintQuality(ctx, *outs[m], img, hole);
                       j[m == 0 ? "retex" : "telea"] = {{"psnr", f.psnr},       {"far_share", f.far_share},
                                                        {"dark_iou", f.dark_iou}, {"coherence", q.coherence},
                                                        {"sharpness", q.sharpness}, {"known_unchanged", q.known_unchanged}};
                     }
                     if (const char* dump = std::getenv("RETEX_BENCH_INPAINT_DUMP")) {
                       fs::create_directories(dump);
                       io::writeImage(fs::path(dump) / "demo_retex.png", c.retex);
                       io::writeImage(fs::path(dump) / "demo_telea.png", c.telea);
                     }
                     return j;
                   }});
  cases.push_back({"inpaint_quality", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j{{"name", "inpaint_quality"}};
                     if (!fs::exists(dataDir() / "photos")) return j;
                     io::ImageReadOptions ro;
                     ro.channels = 3;
                     double sums[3][5] = {};
                     double ms = 0;
                     nlohmann::json per = nlohmann::json::array();
                     int n = 0;
                     bool unchanged = true;
                     std::vector<std::string> files{"photos/opencv_fruits.jpg",    "photos/opencv_building.jpg",
                                                    "photos/skimage_coffee.png",   "photos/mate_wood_plank.jpg",
                                                    "textures/gimp_stone33.png",   "textures/skimage_gravel.png",
                                                    "textures/skimage_brick.png",  "textures/qt3d_walnut_512.png"};
                     if (const char* list = std::getenv("RETEX_BENCH_INPAINT_FILES")) {
                       // Other images (comma-separated, relative to the data dir): held-out checks.
                       files.clear();
                       std::string rest = list;
                       for (std::size_t at; !rest.empty(); rest = at == std::string::npos ? "" : rest.substr(at + 1)) {
                         at = rest.find(',');
                         if (const std::string f = rest.substr(0, at); !f.empty()) files.push_back(f);
                       }
                     }
                     // Longer side the images are scaled to (RETEX_BENCH_INPAINT_SIDE, default 192).
                     double side_px = 192.0;
                     if (const char* e = std::getenv("RETEX_BENCH_INPAINT_SIDE")) side_px = std::max(32.0, std::atof(e));
                     j["longer_side"] = side_px;
                     for (const std::string& file : files) {
                       cv::Mat im = io::readImage(dataDir() / file, ro), img;
                       const double f = side_px / std::max(im.cols, im.rows);
                       cv::resize(im, img, {}, f, f, cv::INTER_AREA);
                       for (int kind = 0; kind < 2; ++kind) {
                         const int side = std::min(img.cols, img.rows) / 4;
                         const cv::Rect area(img.cols / 2 - side / 2, img.rows / 2 - side / 2, side, side);
                         cv::Mat mask = cv::Mat::zeros(img.size(), CV_8UC1);
                         if (kind == 0)
                           mask(area).setTo(255);
                         else
                           mask = blobMask(img.size(), area, 17);
                         const Compared c = complete(ctx, img, mask, true);
                         if (const char* dump = std::getenv("RETEX_BENCH_INPAINT_DUMP")) {
                           // The inputs and the three completions as PNGs, for looking at.
                           const std::string stem = fs::path(file).stem().string() + (kind == 0 ? "_square" : "_blob");
                           fs::create_directories(dump);
                           io::writeImage(fs::path(dump) / (stem + "_mask.png"), mask);
                           io::writeImage(fs::path(dump) / (stem + "_original.png"), img);
                           io::writeImage(fs::path(dump) / (stem + "_retex.png"), c.retex);
                           io::writeImage(fs::path(dump) / (stem + "_telea.png"), c.telea);
                           io::writeImage(fs::path(dump) / (stem + "_shiftmap.png"), c.shiftmap);
                         }
                         const cv::Mat* outs[3] = {&c.retex, &c.telea, &c.shiftmap};
                         nlohmann::json pc{{"image", file}, {"hole", kind == 0 ? "square" : "blob"},
                                           {"width", img.cols}, {"height", img.rows}};
                         for (int m = 0; m < 3; ++m) {
                           const InpaintQuality q = inpaintQuality(ctx, *outs[m], img, mask);
                           sums[m][0] += q.psnr;
                           sums[m][1] += q.coherence;
                           sums[m][2] += q.sharpness;
                           sums[m][3] += q.coherence_seam;
                           sums[m][4] += q.coherence_interior;
                           if (m == 0) unchanged = unchanged && q.known_unchanged;
                           pc[m == 0 ? "retex" : m == 1 ? "telea" : "shiftmap"] = qualityJson(q);
                         }
                         pc["retex_ms"] = c.retex_ms;
                         pc["shiftmap_ms"] = c.shiftmap_ms;
                         per.push_back(pc);
                         ms += c.retex_ms;
                         ++n;
                       }
                     }
                     const char* names[3] = {"retex", "telea", "shiftmap"};
                     for (int m = 0; m < 3; ++m)
                       j[names[m]] = {{"psnr", sums[m][0] / n},
                                      {"coherence", sums[m][1] / n},
                                      {"sharpness", sums[m][2] / n},
                                      {"coherence_seam", sums[m][3] / n},
                                      {"coherence_interior", sums[m][4] / n}};
                     j["retex"]["known_unchanged"] = unchanged;
                     j["retex_mean_ms"] = ms / n;
                     j["cases"] = n;
                     j["per_case"] = per;
                     j["holes"] = "centred square of 1/4 the shorter side, and a blob of 7 discs in the same box";
                     return j;
                   }});
  cases.push_back({"guided", [](cl::Context& ctx, int, const BenchConfig&) {
                     nlohmann::json j{{"name", "guided"}};
                     if (!fs::exists(dataDir() / "textures")) return j;
                     const auto tex = test::realTextures(dataDir(), 192);
                     auto pick = [&](const std::string& want) {
                       for (const auto& [nm, m] : tex)
                         if (nm == want) return m(cv::Rect(0, 0, 192, 192)).clone();
                       return cv::Mat();
                     };
                     nlohmann::json per = nlohmann::json::array();
                     for (auto [na, nb] : {std::pair<std::string, std::string>{"gimp_brick.png", "gimp_marble1.png"},
                                           {"gimp_bark.png", "gimp_granite1.png"},
                                           {"skimage_brick.png", "skimage_gravel.png"}}) {
                       const cv::Mat a = pick(na), b = pick(nb);
                       cv::Mat source, sl = cv::Mat::zeros(192, 384, CV_8UC1), tl = cv::Mat::zeros(384, 384, CV_8UC1);
                       cv::hconcat(a, b, source);
                       sl(cv::Rect(192, 0, 192, 192)).setTo(1);
                       tl(cv::Rect(0, 192, 384, 192)).setTo(1);  // top half from A, bottom half from B
                       if (const char* dump = std::getenv("RETEX_BENCH_GUIDED_DUMP")) {
                         // The inputs as files, for timing the whole `retex synth` process.
                         const fs::path d = fs::path(dump) / (na.substr(0, na.size() - 4) + "_" + nb.substr(0, nb.size() - 4));
                         fs::create_directories(d);
                         io::writeImage(d / "source.png", source);
                         io::writeImage(d / "source_guide.png", cv::Mat(sl * 255));
                         io::writeImage(d / "target_guide.png", cv::Mat(tl * 255));
                       }
                       (void)synthesizeTexture(ctx, source, {64, 64}, {}, 1, sl, tl(cv::Rect(0, 160, 64, 64)).clone());
                       OptimizeResult r;
                       const double ms = wallMs([&] { r = synthesizeTexture(ctx, source, {384, 384}, {}, 1, sl, tl); });
                       const double fid = guideFidelity(r.nnf, sl, tl);
                       const BdsResult ba = bidirectionalSimilarity(ctx, r.image(cv::Rect(0, 0, 384, 192)), a);
                       const BdsResult bb = bidirectionalSimilarity(ctx, r.image(cv::Rect(0, 192, 384, 192)), b);
                       per.push_back({{"a", na}, {"b", nb}, {"ms", ms}, {"fidelity", fid}, {"bds_a", ba.bds},
                                      {"bds_b", bb.bds}, {"mean_region_bds", 0.5 * (ba.bds + bb.bds)}});
                     }
                     j["pairs"] = per;
                     j["device"] = ctx.info().name;
                     j["setup"] = "source 384x192 = [A | B], target 384x384 top half A, bottom half B, default guide weight";
                     return j;
                   }});
  return cases;
}

}  // namespace retex::bench
