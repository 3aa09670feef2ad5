#pragma once
// CGAL 5.5's Surface_mesh_segmentation (CGAL::sdf_values, CGAL::segmentation_from_sdf_values)
// on an io::Mesh: the reference of the SDF tests (tests/geom/sdf_test.cpp) and bench
// (bench/sdf_bench.cpp). Not part of the library.
#include <vector>

#include "io/mesh.h"

namespace retex::test {

struct CgalSdf {
  std::vector<double> values;   // per face: CGAL's post-processed SDF (bilateral, scaled to [0, 1])
  std::vector<int> segment;     // per face: segmentation_from_sdf_values' segment id
  int segments = 0;             // its segment count
  double sdf_ms = 0;            // time of sdf_values
  double segment_ms = 0;        // time of segmentation_from_sdf_values
  bool ok = false;              // every face went into CGAL's Surface_mesh in order
};

// cone_deg: opening angle; rays per face; clusters and lambda for the segmentation.
CgalSdf cgalSdfSegmentation(const io::Mesh& mesh, double cone_deg = 120, int rays = 30, int clusters = 5,
                            double lambda = 0.26);

// Pearson correlation of two equally long series (0 when either is constant).
double pearson(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace retex::test
