// Stage 4: material groups from registrations, mirror symmetry and part adjacency.
#include <catch2/catch.hpp>

#include "core/error.h"
#include "geom/views.h"
#include "pipelines/transfer/grouping.h"
#include "pipelines/transfer/transfer_fixtures.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {

// The chair (seat 0, back 1, legs 2-5) plus a box hidden inside the seat (part 6), rendered
// with one colour per part.
struct ChairScene {
  io::Mesh mesh;
  cv::Mat photo, mask, part;
  std::vector<cv::Vec3f> colors;
};

ChairScene chairScene() {
  ChairScene s;
  s.mesh = boxesMesh({{"seat", {-0.25f, -0.25f, 0.40f}, {0.25f, 0.25f, 0.48f}},
                      {"back", {-0.25f, 0.19f, 0.48f}, {0.25f, 0.25f, 0.95f}},
                      {"leg_a", {-0.25f, -0.25f, 0.0f}, {-0.21f, -0.21f, 0.40f}},
                      {"leg_b", {0.21f, -0.25f, 0.0f}, {0.25f, -0.21f, 0.40f}},
                      {"leg_c", {-0.25f, 0.21f, 0.0f}, {-0.21f, 0.25f, 0.40f}},
                      {"leg_d", {0.21f, 0.21f, 0.0f}, {0.25f, 0.25f, 0.40f}},
                      {"hidden", {-0.1f, -0.1f, 0.42f}, {0.1f, 0.1f, 0.46f}}});
  geom::ViewOptions vo;
  vo.width = vo.height = 200;
  vo.up = {0, 0, 1};
  const geom::Camera cam = geom::viewCamera(s.mesh, 17, vo);
  const geom::RasterMaps maps = geom::rasterize(testContext(), s.mesh, cam);
  s.colors = {{0.6f, 0.3f, 0.2f}, {0.6f, 0.3f, 0.2f}, {0.1f, 0.1f, 0.1f}, {0.1f, 0.1f, 0.1f},
              {0.2f, 0.2f, 0.3f}, {0.2f, 0.2f, 0.3f}, {0.9f, 0.9f, 0.9f}};
  s.photo = cv::Mat(maps.depth.size(), CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < s.photo.rows; ++y)
    for (int x = 0; x < s.photo.cols; ++x) {
      const int p = maps.part.at<int>(y, x);
      if (p >= 0) s.photo.at<cv::Vec3f>(y, x) = s.colors[size_t(p)];
    }
  s.mask = maps.face >= 0;
  s.part = maps.part;
  return s;
}

transfer::Patch patchOn(int part, int side) {
  transfer::Patch p;
  p.part = part;
  p.square = cv::Rect(0, 0, side, side);
  return p;
}

transfer::Registration success(int a, int b, bool ok = true) {
  transfer::Registration r;
  r.a = a;
  r.b = b;
  r.success = ok;
  return r;
}

}  // namespace

TEST_CASE("registered parts merge, mirrored thin legs get plain colours, hidden parts join", "[pipeline]") {
  const ChairScene s = chairScene();
  const std::vector<transfer::Patch> patches{patchOn(0, 40), patchOn(0, 30), patchOn(1, 35)};
  transfer::RegistrationGraph graph;
  graph.pairs = {success(0, 1), success(0, 2), success(1, 2, false)};
  const transfer::Grouping g = transfer::groupMaterials(s.mesh, patches, graph, s.photo, s.mask, s.part);
  CAPTURE(g.reason[0], g.reason[1], g.reason[2], g.reason[3], g.reason[4], g.reason[5], g.reason[6]);
  REQUIRE(g.group_of_part.size() == 7);
  CHECK(g.group_of_part[0] == g.group_of_part[1]);  // seat and back registered
  const transfer::MaterialGroup& wood = g.groups[size_t(g.group_of_part[0])];
  CHECK_FALSE(wood.plain);
  CHECK(wood.largest_patch == 0);
  CHECK(wood.patches == std::vector<int>{0, 2, 1});
  // Legs: mirror pairs across x, thin, plain colours equal to their photo colour.
  CHECK(g.group_of_part[2] == g.group_of_part[3]);
  CHECK(g.group_of_part[4] == g.group_of_part[5]);
  CHECK(g.group_of_part[2] != g.group_of_part[4]);
  CHECK(g.reason[2] == "thin");
  const transfer::MaterialGroup& front = g.groups[size_t(g.group_of_part[2])];
  REQUIRE(front.plain);
  CHECK(cv::norm(front.plain_color - s.colors[2]) < 0.02);
  // The hidden box has no visible pixel and touches nothing: it joins the largest patch's group.
  CHECK(g.reason[6] == "invisible");
  CHECK(g.group_of_part[6] == g.group_of_part[0]);
  CHECK(g.groups.size() == 3);
}

TEST_CASE("without successful registrations patched parts stay apart, a large patchless part joins its neighbour",
          "[pipeline]") {
  const ChairScene s = chairScene();
  {
    const std::vector<transfer::Patch> patches{patchOn(0, 40), patchOn(1, 35)};
    transfer::RegistrationGraph graph;
    graph.pairs = {success(0, 1, false)};
    const transfer::Grouping g = transfer::groupMaterials(s.mesh, patches, graph, s.photo, s.mask, s.part);
    CHECK(g.group_of_part[0] != g.group_of_part[1]);
  }
  {
    // Only the seat has patches: the back is large and patchless, touches the seat and has
    // its colour, so it joins; the legs count as large too now and touch the seat, but their
    // colour differs (near-black against the seat's brown): plain colours of their own.
    transfer::GroupingOptions opt;
    opt.thin_radius = 3;
    const std::vector<transfer::Patch> patches{patchOn(0, 40)};
    const transfer::Grouping g = transfer::groupMaterials(s.mesh, patches, {}, s.photo, s.mask, s.part, opt);
    CAPTURE(g.reason[1], g.reason[2]);
    CHECK(g.reason[1] == "adjacent");
    CHECK(g.group_of_part[1] == g.group_of_part[0]);
    CHECK(g.reason[2] == "unlike");
    CHECK(g.group_of_part[2] != g.group_of_part[0]);
    REQUIRE(g.groups[size_t(g.group_of_part[2])].plain);
    CHECK(cv::norm(g.groups[size_t(g.group_of_part[2])].plain_color - s.colors[2]) < 0.02);
    // Without the colour check the paper's rule joins them to the seat.
    opt.join_min_color_overlap = 0;
    const transfer::Grouping paper = transfer::groupMaterials(s.mesh, patches, {}, s.photo, s.mask, s.part, opt);
    CHECK(paper.group_of_part[2] == paper.group_of_part[0]);
  }
  {
    // No patch anywhere: every part is a plain colour.
    const transfer::Grouping g = transfer::groupMaterials(s.mesh, {}, {}, s.photo, s.mask, s.part);
    for (const auto& mg : g.groups) CHECK(mg.plain);
  }
}

TEST_CASE("grouping rejects mismatched inputs", "[pipeline]") {
  const ChairScene s = chairScene();
  CHECK_THROWS_AS(transfer::groupMaterials(s.mesh, {patchOn(9, 30)}, {}, s.photo, s.mask, s.part), InvalidInput);
  CHECK_THROWS_AS(transfer::groupMaterials(s.mesh, {}, {}, s.photo, s.mask, cv::Mat(3, 3, CV_32SC1)), InvalidInput);
  transfer::GroupingOptions bad;
  bad.min_successes = 0;
  CHECK_THROWS_AS(bad.check(), InvalidArgument);
}

}  // namespace retex::test
