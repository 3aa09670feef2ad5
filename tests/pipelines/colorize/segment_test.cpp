// The colorization's mesh segments (lib/pipelines/colorize/segment.h): the mode names, auto
// keeping a multi-part mesh's parts and segmenting a one-part mesh by its SDF, bad input.
#include <catch2/catch.hpp>

#include "core/error.h"
#include "geom/sdf_segment.h"
#include "pipelines/colorize/segment.h"
#include "scene_fixtures.h"
#include "support/cl_support.h"

namespace retex::test {

TEST_CASE("colorize: segment modes and the automatic choice", "[colorize]") {
  using colorize::Segmentation;
  for (Segmentation s : {Segmentation::automatic, Segmentation::parts, Segmentation::sdf})
    CHECK(colorize::parseSegmentation(colorize::segmentationName(s)) == s);
  CHECK_THROWS_WITH(colorize::parseSegmentation("graph", "--segment"), Catch::Contains("auto, parts or sdf"));
  cl::Context& ctx = testContext();
  const io::Mesh chair = chairMesh();
  REQUIRE(chair.partCount() > 1);
  colorize::MeshSegments out;
  // Several parts: auto keeps them (the same mesh, nothing computed).
  CHECK(&colorize::segmentMesh(ctx, chair, Segmentation::automatic, {}, out) == &chair);
  CHECK(out.used == Segmentation::parts);
  CHECK(!out.mesh);
  // Forced sdf, and auto on a one-part copy: the SDF segments become the parts.
  const io::Mesh whole = geom::meshWithSegments(chair, std::vector<int>(chair.faceCount(), 0), 1, "whole");
  for (auto [mesh, mode] : {std::pair{&chair, Segmentation::sdf}, std::pair{&whole, Segmentation::automatic}}) {
    const io::Mesh& m = colorize::segmentMesh(ctx, *mesh, mode, {}, out);
    CHECK(out.used == Segmentation::sdf);
    REQUIRE(out.mesh);
    CHECK(&m == &*out.mesh);
    CHECK(m.faceCount() == chair.faceCount());
    CHECK(m.partCount() == out.sdf.segments);
    CHECK(m.part_names[0] == "sdf_0");
    // The box chair's boxes join across their separate side vertices: a few segments, not one per side.
    CHECK(out.sdf.segments >= 2);
    CHECK(out.sdf.segments < 12);
    CHECK(out.summary()["segments"] == out.sdf.segments);
  }
  CHECK_THROWS_AS(colorize::segmentMesh(ctx, io::Mesh{}, Segmentation::sdf, {}, out), InvalidInput);
}

}  // namespace retex::test
