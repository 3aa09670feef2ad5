#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "solve/multigrid.h"
#include "solve/multigrid_detail.h"
#include "solve/poisson_fixture.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

using namespace retex::solve;
using namespace retex::solve::detail;

namespace {

PoissonProblem irregularProblem(cv::Size s, std::uint64_t seed, double fixed_density = 1.0 / 400) {
  return irregularPoissonProblem(s, seed, fixed_density);
}

cv::Mat download(const cl::Buffer& b, int w, int h) {
  cv::Mat m(h, w, CV_32FC1);
  b.read(m.data, m.total() * 4);
  return m;
}

cl::Buffer upload(cl::Context& ctx, const cv::Mat& m) {
  cl::Buffer b(ctx, m.total() * m.elemSize());
  b.write(m.data, m.total() * m.elemSize());
  return b;
}

// Sets `args` as the kernel's arguments 0, 1, ... in order; returns the next index.
template <typename... Args>
cl_uint setArgs(cl::Context& ctx, ::cl::Kernel& k, const Args&... args) {
  cl_uint i = 0;
  (ctx.setArg(k, i++, args), ...);
  return i;
}

double relDiff(const cv::Mat& a, const cv::Mat& b) {
  return maxAbsDiff(a, b) / std::max(1.0, cv::norm(b, cv::NORM_INF));
}

}  // namespace

TEST_CASE("multigrid component kernels match their twins on odd sizes", "[kernel][solve]") {
  auto& ctx = testContext();
  int masked_cells = 0, detached_cells = 0;  // the connectivity paths of the transfers are exercised
  for (cv::Size s : {cv::Size(1, 1), cv::Size(17, 13), cv::Size(33, 1), cv::Size(1, 29), cv::Size(257, 131),
                     cv::Size(1031, 777)}) {
    CAPTURE(s.width, s.height, ctx.info().name);
    PoissonProblem p = irregularProblem(s, 7 + s.area(), 0.01);
    Prepared P = prepare(p);
    std::vector<Level> L = buildLevels(P.kind, 1);  // down to one cell: every level kind is exercised
    for (std::size_t l = 0; l < L.size(); ++l) {
      const Level& lv = L[l];
      CAPTURE(l, lv.w, lv.h);
      for (int y = 0; y < lv.h; ++y)
        for (int x = 0; x < lv.w; ++x) {
          masked_cells += (lv.transfer.at<std::uint8_t>(y, x) & kTransferMasked) != 0;
          detached_cells += (lv.transfer.at<std::uint8_t>(y, x) & kTransferDetached) != 0;
        }
      const cv::Mat tcode = lv.transfer;
      cl::Buffer op = lv.fine ? upload(ctx, lv.code) : upload(ctx, coarsePlanes(lv)), kind = upload(ctx, tcode);
      cv::Mat v = randomImage({lv.w, lv.h}, 1, 3 + l, -1, 1), b = randomImage({lv.w, lv.h}, 1, 5 + l, -1, 1);
      for (int y = 0; y < lv.h; ++y)
        for (int x = 0; x < lv.w; ++x)
          if (lv.kind.at<std::uint8_t>(y, x) != kFree) v.at<float>(y, x) = 0;
      const std::string suffix = lv.fine ? "_fine" : "_coarse";
      // smoother: zero-guess red, black, red
      {
        cl::Buffer dv = upload(ctx, v), db = upload(ctx, b);
        cv::Mat t = v.clone();
        auto k = ctx.kernel("solve/multigrid", "mg_smooth" + suffix);
        int step = 0;
        for (auto [color, zg] : {std::pair{0, 1}, {1, 0}, {0, 0}}) {
          cl::Buffer out(ctx, lv.cells() * 4);
          ctx.run(k, rowRange(lv.w, lv.h), op, dv, out, db, lv.w, lv.h, color, zg, kSegment);
          std::swap(dv, out);
          smoothRef(lv, t, b, color, zg != 0);
          CAPTURE(step++);
          CHECK(relDiff(download(dv, lv.w, lv.h), t) <= 1e-5);
        }
      }
      // fused red-black sweep (ping-pong), zero guess then from v
      for (int zg : {1, 0}) {
        cl::Buffer dv = upload(ctx, v), dout(ctx, lv.cells() * 4), db = upload(ctx, b);
        auto k = ctx.kernel("solve/multigrid", "mg_sweep" + suffix);
        const ::cl::NDRange local = ctx.localSize(k, {std::size_t(lv.w), std::size_t(lv.h)});
        cl_uint a = setArgs(ctx, k, op, dv, dout, db, lv.w, lv.h, zg);
        REQUIRE(k.setArg(a++, ::cl::Local((local[0] + 4) * (local[1] + 4) * 4)) == CL_SUCCESS);
        const ::cl::NDRange global((lv.w + local[0] - 1) / local[0] * local[0], (lv.h + local[1] - 1) / local[1] * local[1]);
        REQUIRE(ctx.queue().enqueueNDRangeKernel(k, ::cl::NullRange, global, local) == CL_SUCCESS);
        cv::Mat t = v.clone();
        smoothRef(lv, t, b, 0, zg != 0);
        smoothRef(lv, t, b, 1, false);
        CAPTURE(zg);
        CHECK(relDiff(download(dout, lv.w, lv.h), t) <= 1e-5);
      }
      // smoothing pass (row pipeline): equals the prolongation (post-smoothing passes) and then
      // `sweeps` red then black half-sweeps
      {
        cv::Mat ec;  // a coarse correction, 0 at non-free coarse cells
        if (l + 1 < L.size()) {
          const Level& c = L[l + 1];
          ec = randomImage({c.w, c.h}, 1, 11 + l, -1, 1);
          ec.setTo(0, c.kind != kFree);
        }
        for (int band : {passBand(lv.h), 1, 3})
          for (int sweeps : {1, 2})
            for (int mode : {0, 1, 2}) {  // zero guess, from v, prolongation + from v
              if (mode == 2 && ec.empty()) continue;
              const int zg = mode == 0, pro = mode == 2;
              cl::Buffer dv = upload(ctx, v), dout(ctx, lv.cells() * 4), db = upload(ctx, b),
                         ring(ctx, passRingFloats(lv.w, lv.h, band, sweeps, pro) * 4 + 4),
                         dec = pro ? upload(ctx, ec) : upload(ctx, v);
              auto k = ctx.kernel("solve/multigrid", "mg_smooth_rows" + suffix);
              // the fine level's pass also forms (z.r, z.rold) per row: here rold = v
              cl::Buffer part(ctx, std::size_t(lv.h) * 8);
              setArgs(ctx, k, op, dv, dout, db, lv.w, lv.h, zg, sweeps, pro, dec, pro ? L[l + 1].w : 1,
                      pro ? L[l + 1].h : 1, kind, band, ring, dv, part, int(lv.fine));
              REQUIRE(ctx.queue().enqueueNDRangeKernel(k, ::cl::NullRange, ::cl::NDRange(bands(lv.h, band)),
                                                       ::cl::NullRange) == CL_SUCCESS);
              cv::Mat t = v.clone();
              if (pro) prolongRef(lv, L[l + 1], ec, t);
              for (int sw = 0; sw < sweeps; ++sw) {
                smoothRef(lv, t, b, 0, zg != 0 && sw == 0);
                smoothRef(lv, t, b, 1, false);
              }
              CAPTURE(band, sweeps, mode);
              const cv::Mat got = download(dout, lv.w, lv.h);
              CHECK(relDiff(got, t) <= 1e-5);
              if (lv.fine) {
                std::vector<cv::Vec2f> pr(lv.h);
                part.read(pr.data(), pr.size() * 8);
                double zr = 0, zo = 0;
                for (auto q : pr) {
                  zr += q[0];
                  zo += q[1];
                }
                CHECK(zr == Approx(got.dot(b)).epsilon(1e-4).margin(1e-4));
                CHECK(zo == Approx(got.dot(v)).epsilon(1e-4).margin(1e-4));
              }
            }
      }
      // residual
      {
        cl::Buffer dv = upload(ctx, v), db = upload(ctx, b), dr(ctx, lv.cells() * 4);
        auto k = ctx.kernel("solve/multigrid", "mg_residual" + suffix);
        ctx.run(k, rowRange(lv.w, lv.h), op, dv, db, dr, lv.w, lv.h, kind, 0, kSegment);
        cv::Mat t;
        residualRef(lv, v, b, t);
        CHECK(relDiff(download(dr, lv.w, lv.h), t) <= 1e-5);
        if (l + 1 < L.size()) {  // fused first step of the restriction
          ctx.run(k, rowRange(lv.w, lv.h), op, dv, db, dr, lv.w, lv.h, kind, 1, kSegment);
          CHECK(relDiff(download(dr, lv.w, lv.h), restrictScaleRef(lv, L[l + 1], t)) <= 1e-5);
        }
      }
      if (l + 1 < L.size()) {
        const Level& c = L[l + 1];
        const cv::Mat ctcode = c.transfer;
        cl::Buffer ckind = upload(ctx, ctcode);
        // residual and restriction in one pass: equals restrictRef(residualRef)
        for (int band : {passBand(c.h), 1, 3}) {
          cl::Buffer dv = upload(ctx, v), db = upload(ctx, b), dbc(ctx, c.cells() * 4),
                     ring(ctx, restrictRingFloats(lv.w, c.h, band) * 4);
          auto k = ctx.kernel("solve/multigrid", "mg_residual_restrict" + suffix);
          setArgs(ctx, k, op, dv, db, lv.w, lv.h, kind, ckind, dbc, c.w, c.h, band, ring);
          REQUIRE(ctx.queue().enqueueNDRangeKernel(k, ::cl::NullRange, ::cl::NDRange(bands(c.h, band)),
                                                   ::cl::NullRange) == CL_SUCCESS);
          cv::Mat rr, tb;
          residualRef(lv, v, b, rr);
          restrictRef(lv, c, rr, tb);
          CAPTURE(band);
          CHECK(relDiff(download(dbc, c.w, c.h), tb) <= 1e-5);
        }
        // restriction (from the scaled residual)
        cl::Buffer dr = upload(ctx, restrictScaleRef(lv, c, b)), dbc(ctx, c.cells() * 4);
        auto rk = ctx.kernel("solve/multigrid", "mg_restrict");
        ctx.run(rk, rowRange(c.w, c.h), dr, lv.w, lv.h, kind, ckind, dbc, c.w, c.h, kSegment);
        cv::Mat tb;
        restrictRef(lv, c, b, tb);
        CHECK(relDiff(download(dbc, c.w, c.h), tb) <= 1e-5);
        // prolongation
        cv::Mat ec = randomImage({c.w, c.h}, 1, 9 + l, -1, 1);
        for (int y = 0; y < c.h; ++y)
          for (int x = 0; x < c.w; ++x)
            if (c.kind.at<std::uint8_t>(y, x) != kFree) ec.at<float>(y, x) = 0;
        cl::Buffer dec = upload(ctx, ec), dv = upload(ctx, v);
        auto pk = ctx.kernel("solve/multigrid", "mg_prolong");
        ctx.run(pk, rowRange(lv.w, lv.h), dec, c.w, c.h, kind, dv, lv.w, lv.h, kSegment);
        cv::Mat tv = v.clone();
        prolongRef(lv, c, ec, tv);
        CHECK(relDiff(download(dv, lv.w, lv.h), tv) <= 1e-5);
      }
    }
  }
  CAPTURE(masked_cells, detached_cells);
  CHECK(masked_cells > 0);
  CHECK(detached_cells > 0);
}

TEST_CASE("outer-loop kernels match their twins on odd sizes", "[kernel][solve]") {
  auto& ctx = testContext();
  for (cv::Size s : {cv::Size(1, 1), cv::Size(17, 13), cv::Size(33, 1), cv::Size(1, 29), cv::Size(257, 131),
                     cv::Size(1031, 777)}) {
    CAPTURE(s.width, s.height, ctx.info().name);
    PoissonProblem p = irregularProblem(s, 3 + s.area(), 0.01);
    Prepared P = prepare(p);
    const Level fine = fineLevel(P.kind);
    const int w = s.width, h = s.height, n = int(s.area());
    // x = hi + lo: coordinate-sized smooth values (a plane at ~1000 plus small noise) with a
    // small low part; fixed cells hold their values
    cv::Mat hi = randomImage(s, 1, 17, 0, 0.01f), lo = randomImage(s, 1, 19, -1e-5f, 1e-5f);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) hi.at<float>(y, x) += float(1000 + x + 0.3 * y);
    P.value.copyTo(hi, P.kind == kFixed);
    lo.setTo(0, P.kind != kFree);
    cv::Mat xd, lod;
    hi.convertTo(xd, CV_64FC1);
    lo.convertTo(lod, CV_64FC1);
    xd += lod;
    cl::Buffer code = upload(ctx, fine.code), dh = upload(ctx, hi), dl = upload(ctx, lo), db = upload(ctx, P.rhs),
               dr(ctx, std::size_t(n) * 4);
    auto res = ctx.kernel("solve/multigrid", "mg_outer_residual");
    const ::cl::NDRange brange(bands(h));
    cl::Buffer part(ctx, std::size_t(std::max(h, n / 64 + 1)) * 8);
    auto rowSums = [&](std::size_t count) {
      std::vector<cv::Vec2f> pr(count);
      part.read(pr.data(), pr.size() * 8);
      std::pair<double, double> acc{0, 0};
      for (auto v : pr) {
        acc.first += v[0];
        acc.second += v[1];
      }
      return acc;
    };
    auto launch = [&](::cl::Kernel& k, auto&&... args) {
      cl_uint i = 0;
      (ctx.setArg(k, i++, args), ...);
      REQUIRE(ctx.queue().enqueueNDRangeKernel(k, ::cl::NullRange, brange, ::cl::NDRange(1)) == CL_SUCCESS);
    };
    // mixed: the float-float residual rounds the double residual; its row norms sum to ||r||^2
    launch(res, code, dh, dl, db, dr, w, h, 1, kBand, part);
    cv::Mat rd;
    residualDouble(P, xd, &rd);
    cv::Mat rdf;
    rd.convertTo(rdf, CV_32FC1);
    const cv::Mat rgot = download(dr, w, h);
    const double ff_err = maxAbsDiff(rgot, rdf);
    CHECK(ff_err <= 1e-6 * std::max(1.0, cv::norm(rdf, cv::NORM_INF)));
    CHECK(rowSums(h).first == Approx(rgot.dot(rgot)).epsilon(1e-5).margin(1e-6));
    // float: the level residual twin on x = hi
    launch(res, code, dh, dl, db, dr, w, h, 0, kBand, part);
    cv::Mat rf;
    residualRef(fine, hi, P.rhs, rf);
    CHECK(relDiff(download(dr, w, h), rf) <= 1e-5);
    if (n > 1000) CHECK(maxAbsDiff(rf, rdf) > 10 * ff_err);  // float alone is far off (ulp of 1000 ~ 6e-5)
    // CG direction: p' = z + beta p, (p'.A p', p'.r)
    cv::Mat z = randomImage(s, 1, 29, -1, 1), pv = randomImage(s, 1, 31, -1, 1), rr = randomImage(s, 1, 37, -1, 1);
    z.setTo(0, P.kind != kFree);
    pv.setTo(0, P.kind != kFree);
    cl::Buffer dz = upload(ctx, z), dp = upload(ctx, pv), dpo(ctx, std::size_t(n) * 4), drr = upload(ctx, rr),
               scratch(ctx, bands(h) * std::size_t(w) * 4);
    auto dir = ctx.kernel("solve/multigrid", "mg_cg_direction");
    launch(dir, code, dz, dp, dpo, drr, 0.5f, w, h, kBand, scratch, part);
    cv::Mat pt = z + 0.5f * pv, qt, zero = cv::Mat::zeros(s, CV_32FC1);
    residualRef(fine, pt, zero, qt);
    qt = -qt;  // A p'
    CHECK(relDiff(download(dpo, w, h), pt) <= 1e-6);
    {
      const auto [pq, pr] = rowSums(h);
      CHECK(pq == Approx(pt.dot(qt)).epsilon(1e-4).margin(1e-4));
      CHECK(pr == Approx(pt.dot(rr)).epsilon(1e-4).margin(1e-4));
    }
    // update x += alpha p' in float-float, with the recursive residual r_out = r_in - alpha A p'
    auto upd = ctx.kernel("solve/multigrid", "mg_cg_update");
    cl::Buffer drout(ctx, std::size_t(n) * 4);
    launch(upd, code, dh, dl, dpo, 0.75f, w, h, 1, drr, drout, 1, kBand, part);
    {
      cv::Mat expect_r = rr - 0.75f * qt;
      expect_r.setTo(0, P.kind != kFree);
      const cv::Mat got_r = download(drout, w, h);
      CHECK(maxAbsDiff(got_r, expect_r) <= 1e-5);
      CHECK(rowSums(h).first == Approx(got_r.dot(got_r)).epsilon(1e-5).margin(1e-6));
    }
    cv::Mat nh = download(dh, w, h), nl = download(dl, w, h), got, gl, ed;
    nh.convertTo(got, CV_64FC1);
    nl.convertTo(gl, CV_64FC1);
    got += gl;
    pt.setTo(0, P.kind != kFree);
    pt.convertTo(ed, CV_64FC1);
    cv::Mat expect = xd + double(0.75f) * ed;
    CHECK(cv::norm(got, expect, cv::NORM_INF) <= 1e-9 * 1000);
    // the stand-alone dot product pass
    auto dot = ctx.kernel("solve/multigrid", "mg_dot2");
    const int chunk = 64, groups = (n + chunk - 1) / chunk;
    ctx.run(dot, {std::size_t(groups), 1}, dz, dp, dz, n, chunk, part);
    const auto [a, b] = rowSums(groups);
    CHECK(a == Approx(z.dot(pv)).epsilon(1e-4).margin(1e-4));
    CHECK(b == Approx(z.dot(z)).epsilon(1e-4).margin(1e-4));
  }
}

TEST_CASE("multigrid levels: coarse cells follow their children, faces keep the masked operator", "[solve]") {
  cv::Mat kind(4, 5, CV_8UC1, cv::Scalar(kFree));
  kind.at<std::uint8_t>(0, 0) = kOutside;
  kind.at<std::uint8_t>(3, 4) = kFixed;
  Level f = fineLevel(kind);
  Level c = coarsen(f);
  REQUIRE(c.w == 3);
  REQUIRE(c.h == 2);
  CHECK(c.kind.at<std::uint8_t>(0, 0) == kFree);  // 3 of 4 children free
  CHECK(c.kind.at<std::uint8_t>(1, 2) == kFree);  // children (4, 2) free and (4, 3) fixed
  const cv::Vec4f k00 = c.coef.at<cv::Vec4f>(0, 0), k12 = c.coef.at<cv::Vec4f>(1, 2);
  CHECK(k00[0] == 1.0f);  // two fine faces cross the east face: 0.5 * 2
  CHECK(k00[1] == 1.0f);
  // an isolated fixed sibling half a child spacing from the centre: point coupling 1 / 0.5
  CHECK(k12[3] == 0.0f);
  CHECK(c.dpoint.at<float>(1, 2) == 2.0f);
  CHECK(k12[2] == 2.0f + c.coef.at<cv::Vec4f>(1, 1)[0] + c.coef.at<cv::Vec4f>(0, 2)[1]);
  PoissonProblem solid;
  solid.domain = cv::Mat(4, 5, CV_8UC1, cv::Scalar(1));
  solid.fixed = cv::Mat::zeros(4, 5, CV_8UC1);
  solid.fixed.at<std::uint8_t>(3, 4) = 1;
  CHECK(prepare(solid).pinned == 0);
  solid.fixed.setTo(0);
  CHECK(prepare(solid).pinned == 1);
}

TEST_CASE("coarsening keeps the two sides of a thin wall apart", "[solve]") {
  // A one-pixel wall (fine column 5, rows 0-11) of a 16x16 domain: at level 2 the 2x2 block of
  // level-1 columns 2 (fine 4-5: left of the wall) and 3 (fine 6-7: right) holds cells of both
  // sides with no face between them. One side stays with the block, the other joins the block
  // to the east (its side); the restriction of both coarse cells masks the moved cells.
  cv::Mat kind(16, 16, CV_8UC1, cv::Scalar(kFree));
  for (int y = 0; y < 12; ++y) kind.at<std::uint8_t>(y, 5) = kOutside;
  kind.at<std::uint8_t>(15, 0) = kFixed;
  kind.at<std::uint8_t>(0, 15) = kFixed;
  std::vector<Level> L = buildLevels(kind, 1);
  REQUIRE(L.size() >= 3);
  const Level& l1 = L[1];
  for (int y = 0; y < 6; ++y) {  // level-1 rows covered by the wall
    CAPTURE(y);
    const bool left = l1.transfer.at<std::uint8_t>(y, 2) & kTransferDetached;
    const bool right = l1.transfer.at<std::uint8_t>(y, 3) & kTransferDetached;
    CHECK(left != right);
    CHECK(!(l1.transfer.at<std::uint8_t>(y, 1) & kTransferDetached));
    // a moved cell's correction comes from its owner, the x side of its stencil
    if (right) CHECK((l1.transfer.at<std::uint8_t>(y, 3) & kTransferX));
    if (left) CHECK((l1.transfer.at<std::uint8_t>(y, 2) & kTransferX));
  }
  // the level-2 cells of block column 1 restrict with masks
  CHECK((L[2].transfer.at<std::uint8_t>(0, 1) & kTransferMasked));
  // the two sides are separated at level 2 where the wall runs: whichever of columns 1 / 2
  // (left of the wall: column 0 and the kept side) the face crosses, one face of block row 0 is 0
  const float f01 = L[2].coef.at<cv::Vec4f>(0, 0)[0], f12 = L[2].coef.at<cv::Vec4f>(0, 1)[0];
  CHECK((f01 == 0.0f || f12 == 0.0f));
  // and the solve converges
  PoissonProblem p;
  p.domain = kind != kOutside;
  p.fixed = kind == kFixed;
  p.value = cv::Mat::zeros(16, 16, CV_32FC1);
  p.value.at<float>(15, 0) = 100.f;
  MultigridOptions o;
  o.coarsest_cells = 1;
  cv::Mat x;
  MultigridReport r = ref::solvePoisson(p, x, o);
  CHECK(r.relative_residual <= o.tolerance);
  const cv::Mat direct = solvePoissonDirect(p);
  CHECK(cv::norm(x, direct, cv::NORM_INF, p.domain) <= 1e-3);
}

TEST_CASE("random masks with thin walls, holes and scattered points: solves match the direct solve", "[pipeline][solve]") {
  // Stresses the connectivity-following coarsening (split blocks, moved groups, groups without a
  // coarse cell, routed and dropped faces, the floating fallback) on many small problems, with
  // the default and with a deep (16-cell) coarsest level. Measured on 3000 such cases: none
  // failed, worst mean cycle ratio 0.53.
  auto& ctx = testContext();
  for (int t = 0; t < 60; ++t) {
    cv::RNG rng(1000 + t);
    const cv::Size s(rng.uniform(20, 160), rng.uniform(20, 160));
    PoissonProblem p;
    p.domain = cv::Mat(s, CV_8UC1, cv::Scalar(255));
    for (int i = rng.uniform(0, 12); i > 0; --i)
      cv::circle(p.domain, {rng.uniform(0, s.width), rng.uniform(0, s.height)}, rng.uniform(1, 20), 0, -1);
    for (int i = rng.uniform(0, 6); i > 0; --i)
      cv::line(p.domain, {rng.uniform(0, s.width), rng.uniform(0, s.height)},
               {rng.uniform(0, s.width), rng.uniform(0, s.height)}, 0, rng.uniform(1, 3));
    if (cv::countNonZero(p.domain) == 0) continue;
    p.fixed = cv::Mat::zeros(s, CV_8UC1);
    p.value = cv::Mat::zeros(s, CV_32FC1);
    const double density = rng.uniform(0.0, 0.02);
    for (int i = int(s.area() * density); i > 0; --i) {
      const int x = rng.uniform(0, s.width), y = rng.uniform(0, s.height);
      if (!p.domain.at<std::uint8_t>(y, x)) continue;
      p.fixed.at<std::uint8_t>(y, x) = 1;
      p.value.at<float>(y, x) = rng.uniform(0.f, 300.f);
    }
    p.rhs = cv::Mat(s, CV_32FC1);
    rng.fill(p.rhs, cv::RNG::UNIFORM, -1, 1);
    MultigridOptions o;
    o.coarsest_cells = t % 2 ? 4096 : 16;
    o.max_cycles = 40;
    CAPTURE(t, s.width, s.height, o.coarsest_cells);
    cv::Mat x, xt;
    const MultigridReport r = solvePoisson(ctx, p, x, o), rt = ref::solvePoisson(p, xt, o);
    const cv::Mat direct = solvePoissonDirect(p);
    double lo = 0, hi = 0;
    cv::minMaxLoc(direct, &lo, &hi, nullptr, nullptr, p.domain);
    const double range = std::max(1.0, hi - lo);
    CAPTURE(r.cycles, r.relative_residual, rt.relative_residual);
    CHECK(r.relative_residual <= o.tolerance);
    CHECK(rt.relative_residual <= o.tolerance);
    CHECK(cv::norm(x, direct, cv::NORM_INF, p.domain) <= 1e-3 * range);
    CHECK(cv::norm(xt, direct, cv::NORM_INF, p.domain) <= 1e-3 * range);
  }
}

TEST_CASE("multigrid V-cycles cut the residual on a 1024^2 irregular masked problem", "[pipeline][solve]") {
  auto& ctx = testContext();
  PoissonProblem p = irregularProblem({1024, 1024}, 42);
  MultigridOptions o;
  o.max_cycles = 8;
  o.tolerance = 1e-12;
  o.double_output = true;  // the float32 output alone rounds to ~1e-6 relative residual
  cv::Mat x;
  MultigridReport r = solvePoisson(ctx, p, x, o);
  REQUIRE(r.cycles == 8);
  std::string h;
  for (double v : r.history) h += std::to_string(v) + " ";
  CAPTURE(h, r.levels);
  // Every cycle cuts the residual at least 5x (measured 5.4-14x; before the coarsening followed
  // the domain's connectivity, cycles 5-8 managed only 2-4x: the slit and the gaps between
  // nearly touching holes were merged into coarse cells).
  CHECK(r.history[0] <= 0.2);
  for (std::size_t i = 1; i < r.history.size(); ++i) CHECK(r.history[i] <= 0.2 * r.history[i - 1]);
  const double check = relativeResidual(p, x, p.value);
  CHECK(check == Approx(r.relative_residual).epsilon(0.5));
  // The plain stationary V-cycle (no CG acceleration) converges too: at least 3x per cycle
  // (measured 3.6-14x; before, its rate decayed to 0.57 by the tenth cycle).
  o.krylov = false;
  MultigridReport plain = solvePoisson(ctx, p, x, o);
  std::string ph;
  for (double v : plain.history) ph += std::to_string(v) + " ";
  CAPTURE(ph);
  for (std::size_t i = 1; i < plain.history.size(); ++i) CHECK(plain.history[i] <= 0.34 * plain.history[i - 1]);
  o.krylov = true;
  // The F-cycle cuts the residual at least 5x in every cycle, with and without the CG
  // acceleration (measured: 9-28x with, ~7x steady without).
  o.cycle = MultigridOptions::Cycle::F;
  o.max_cycles = 6;
  for (bool krylov : {true, false}) {
    o.krylov = krylov;
    MultigridReport f = solvePoisson(ctx, p, x, o);
    std::string fh;
    for (double v : f.history) fh += std::to_string(v) + " ";
    CAPTURE(krylov, fh);
    REQUIRE(f.cycles == 6);
    CHECK(f.history[0] <= 0.2);
    for (std::size_t i = 1; i < f.history.size(); ++i) CHECK(f.history[i] <= 0.2 * f.history[i - 1]);
  }
}

TEST_CASE("multigrid matches the Eigen direct solve on a 128^2 problem", "[pipeline][solve]") {
  auto& ctx = testContext();
  PoissonProblem p = irregularProblem({128, 128}, 5, 1.0 / 200);
  cv::Mat direct = solvePoissonDirect(p);
  double lo, hi;
  cv::Mat finite = direct.clone();
  cv::patchNaNs(finite, 0);
  cv::minMaxLoc(finite, &lo, &hi, nullptr, nullptr, p.domain != 0);
  const double range = hi - lo;
  for (auto cyc : {MultigridOptions::Cycle::V, MultigridOptions::Cycle::F}) {
    MultigridOptions o;
    o.cycle = cyc;
    o.tolerance = 1e-8;
    o.coarsest_cells = 64;
    cv::Mat x, xt;
    MultigridReport r = solvePoisson(ctx, p, x, o);
    MultigridReport rt = ref::solvePoisson(p, xt, o);
    CAPTURE(int(cyc), r.cycles, rt.cycles, r.relative_residual, range);
    CHECK(r.relative_residual <= 1e-8);
    CHECK(rt.relative_residual <= 1e-8);
    cv::Mat d = cv::abs(x - direct), dt = cv::abs(xt - direct);
    cv::patchNaNs(d, 0);
    cv::patchNaNs(dt, 0);
    CHECK(cv::norm(d, cv::NORM_INF) <= 1e-4 * range);
    CHECK(cv::norm(dt, cv::NORM_INF) <= 1e-4 * range);
    CHECK(std::isnan(x.at<float>(0, 128 / 3 + 1)) == (p.domain.at<std::uint8_t>(0, 128 / 3 + 1) == 0));
    // the fused one-pass sweeps compute the same cycle
    o.fused_sweeps = true;
    cv::Mat xfused;
    MultigridReport rf = solvePoisson(ctx, p, xfused, o);
    CHECK(rf.cycles == r.cycles);
    cv::Mat dfu = cv::abs(xfused - x);
    cv::patchNaNs(dfu, 0);
    CHECK(cv::norm(dfu, cv::NORM_INF) <= 1e-6 * range);
  }
}

TEST_CASE("mixed precision reaches 1e-6 where float32 alone stalls", "[pipeline][solve]") {
  auto& ctx = testContext();
  // Coordinate-sized values (~300) and an initial guess close to the solution (the plane the
  // Dirichlet points sample): the initial residual is small against x, and float32 residuals
  // carry rounding noise (~eps * 4 |x|) far above 1e-6 of it.
  PoissonProblem p = irregularProblem({256, 256}, 9);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x)
      if (!p.fixed.at<std::uint8_t>(y, x)) p.value.at<float>(y, x) = float(x + 0.3 * y);
  MultigridOptions o;
  o.max_cycles = 30;
  cv::Mat x;
  MultigridReport mixed = solvePoisson(ctx, p, x, o);
  o.double_output = true;
  MultigridReport mixed_d = solvePoisson(ctx, p, x, o);
  CHECK(mixed.relative_residual <= 1e-6);
  CHECK(mixed_d.relative_residual <= 1e-6);
  CHECK(relativeResidual(p, x, p.value) <= 1e-6);  // measured independently, in double, on the CV_64F x
  o.mixed_precision = false;
  o.double_output = false;
  cv::Mat xf;
  MultigridReport single = solvePoisson(ctx, p, xf, o);
  CAPTURE(mixed.cycles, mixed_d.cycles, single.relative_residual, single.cycles);
  CHECK(single.relative_residual > 1e-5);  // stalls (2.2e-4 on PoCL)
  CHECK(relativeResidual(p, xf, p.value) > 1e-5);
}

TEST_CASE("whole solves on odd sizes match the twin and the direct solve", "[pipeline][solve]") {
  auto& ctx = testContext();
  for (cv::Size s : {cv::Size(1, 29), cv::Size(33, 1), cv::Size(17, 13), cv::Size(257, 131), cv::Size(130, 67)}) {
    for (int post : {2, 1, 3, 0}) {
      CAPTURE(s.width, s.height, post, ctx.info().name);
      PoissonProblem p = irregularProblem(s, 13 + s.area(), 0.02);
      MultigridOptions o;
      o.tolerance = 1e-7;
      o.coarsest_cells = 16;  // several levels even on the small sizes
      o.post_smooth = post;
      o.pre_smooth = post == 0 ? 3 : 2;  // pre_smooth 2 + post 3 = two passes after the prolongation
      o.max_cycles = 200;
      cv::Mat x, xt;
      MultigridReport r = solvePoisson(ctx, p, x, o);
      MultigridReport rt = ref::solvePoisson(p, xt, o);
      CAPTURE(r.cycles, rt.cycles, r.relative_residual, rt.relative_residual);
      CHECK(r.relative_residual <= 1e-7);
      CHECK(rt.relative_residual <= 1e-7);
      CHECK(std::abs(r.cycles - rt.cycles) <= 2);
      CHECK(r.bytes_moved == Approx(rt.bytes_moved).epsilon(0.25));
      const cv::Mat direct = solvePoissonDirect(p);
      double lo, hi;
      cv::Mat finite = direct.clone();
      cv::patchNaNs(finite, 0);
      cv::minMaxLoc(finite, &lo, &hi, nullptr, nullptr, p.domain != 0);
      cv::Mat d = cv::abs(x - direct);
      cv::patchNaNs(d, 0);
      CHECK(cv::norm(d, cv::NORM_INF) <= 1e-4 * std::max(1.0, hi - lo));
    }
  }
}

TEST_CASE("solves through a buffer pool reuse its buffers and give the same results", "[pipeline][solve]") {
  auto& ctx = testContext();
  const cv::Size s(257, 131);
  MultigridOptions o;
  o.coarsest_cells = 16;
  cl::BufferPool pool;
  // a first problem leaves its values in the pooled buffers; the second, another domain and
  // scale, must not see them
  PoissonProblem a = irregularProblem(s, 5, 0.02);
  a.rhs *= 1000.f;
  cv::Mat xa;
  (void)solvePoisson(ctx, a, xa, o, &pool);
  const std::size_t held = pool.heldBytes(), buffers = pool.heldBuffers();
  CHECK(buffers >= 12);  // per level e, e2, b, kind, op; the outer loop's vectors
  CHECK(held >= std::size_t(s.area()) * 40);
  PoissonProblem p = irregularProblem(s, 6, 0.02);
  cv::Mat pooled, fresh;
  const MultigridReport rp = solvePoisson(ctx, p, pooled, o, &pool);
  const MultigridReport rf = solvePoisson(ctx, p, fresh, o);
  CHECK(pool.heldBytes() == held);  // every buffer came from the pool and went back
  CHECK(pool.heldBuffers() == buffers);
  CHECK(rp.cycles == rf.cycles);
  CHECK(rp.relative_residual == rf.relative_residual);
  auto nanMask = [](const cv::Mat& m) {
    cv::Mat k(m.size(), CV_8UC1);
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x) k.at<std::uint8_t>(y, x) = std::isnan(m.at<float>(y, x)) ? 255 : 0;
    return k;
  };
  const cv::Mat nan_p = nanMask(pooled), nan_f = nanMask(fresh);
  CHECK(cv::countNonZero(nan_p != nan_f) == 0);
  CHECK(cv::countNonZero(nan_p) == s.area() - cv::countNonZero(p.domain));
  cv::Mat d = cv::abs(pooled - fresh);
  cv::patchNaNs(d, 0);
  CHECK(cv::norm(d, cv::NORM_INF) == 0.0);
  // another size takes new buffers and adds them to the pool
  cv::Mat small;
  const MultigridReport rs = solvePoisson(ctx, irregularProblem({65, 33}, 7, 0.02), small, o, &pool);
  CHECK(rs.relative_residual <= o.tolerance);
  CHECK(pool.heldBuffers() > buffers);
}

TEST_CASE("F-cycle converges at least as fast as the V-cycle (kernel and twin)", "[pipeline][solve]") {
  auto& ctx = testContext();
  PoissonProblem p = irregularProblem({300, 200}, 11);
  MultigridOptions o;
  o.tolerance = 1e-6;
  o.coarsest_cells = 16;
  cv::Mat x;
  MultigridReport v = solvePoisson(ctx, p, x, o);
  o.cycle = MultigridOptions::Cycle::F;
  MultigridReport f = solvePoisson(ctx, p, x, o);
  cv::Mat xt;
  MultigridReport ft = ref::solvePoisson(p, xt, o);
  CAPTURE(v.cycles, f.cycles, ft.cycles);
  CHECK(f.relative_residual <= 1e-6);
  CHECK(ft.relative_residual <= 1e-6);
  CHECK(f.cycles <= v.cycles);
  CHECK(std::abs(f.cycles - ft.cycles) <= 2);
}

TEST_CASE("singular components (no fixed pixel) are pinned, never NaN", "[pipeline][solve]") {
  auto& ctx = testContext();
  PoissonProblem p;
  p.domain = cv::Mat::zeros(64, 80, CV_8UC1);
  cv::rectangle(p.domain, {0, 0}, {30, 63}, 255, -1);   // touches three borders, no Dirichlet
  cv::circle(p.domain, {60, 30}, 12, 255, -1);          // a second component, no Dirichlet
  p.rhs = cv::Mat::zeros(64, 80, CV_32FC1);
  // compatible right-hand side on each component (zero sum): a dipole
  p.rhs.at<float>(10, 10) = 1;
  p.rhs.at<float>(50, 20) = -1;
  p.rhs.at<float>(25, 55) = 0.5f;
  p.rhs.at<float>(35, 65) = -0.5f;
  cv::Mat x, xt;
  MultigridReport r = solvePoisson(ctx, p, x, {});
  MultigridReport rt = ref::solvePoisson(p, xt, {});
  CHECK(r.pinned == 2);
  CHECK(rt.pinned == 2);
  CHECK(r.relative_residual <= 1e-6);
  cv::Mat direct = solvePoissonDirect(p);
  cv::Mat d = cv::abs(x - direct);
  bool nan_inside = false;
  for (int y = 0; y < 64; ++y)
    for (int xx = 0; xx < 80; ++xx)
      if (p.domain.at<std::uint8_t>(y, xx) && !std::isfinite(x.at<float>(y, xx))) nan_inside = true;
  CHECK_FALSE(nan_inside);
  cv::patchNaNs(d, 0);
  CHECK(cv::norm(d, cv::NORM_INF) <= 1e-3);
  // the pinned pixel keeps its initial value (0): the first pixel in raster order
  CHECK(x.at<float>(0, 0) == 0.0f);
}

TEST_CASE("bad Poisson input throws InvalidArgument naming the field", "[solve]") {
  auto& ctx = testContext();
  cv::Mat x;
  PoissonProblem p;
  p.domain = cv::Mat::zeros(16, 16, CV_8UC1);
  CHECK_THROWS_AS(solvePoisson(ctx, p, x), InvalidArgument);  // empty domain
  p.domain.setTo(255);
  p.rhs = cv::Mat::zeros(15, 16, CV_32FC1);
  try {
    solvePoisson(ctx, p, x);
    FAIL("size mismatch accepted");
  } catch (const InvalidArgument& e) {
    CHECK(e.subject() == "rhs");
  }
  p.rhs = cv::Mat();
  p.value = cv::Mat::zeros(16, 16, CV_64FC1);
  CHECK_THROWS_AS(ref::solvePoisson(p, x), InvalidArgument);
  p.value = cv::Mat();
  p.fixed = cv::Mat::ones(16, 16, CV_8UC1);
  p.domain.at<std::uint8_t>(3, 3) = 0;
  CHECK_THROWS_AS(solvePoissonDirect(p), InvalidArgument);  // fixed outside the domain
  PoissonProblem empty;
  CHECK_THROWS_AS(relativeResidual(empty, x, x), InvalidArgument);
  MultigridOptions o;
  o.tolerance = 0;
  p.fixed = cv::Mat();
  CHECK_THROWS_AS(solvePoisson(ctx, p, x, o), InvalidArgument);
}

}  // namespace retex::test
