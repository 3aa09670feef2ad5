// Thin-plate RBF interpolation (lib/solve/thin_plate.h): exact at the centres, reproduces
// affine functions, a subsampled fit of a smooth function, and the input checks.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/error.h"
#include "core/rng.h"
#include "solve/thin_plate.h"

namespace retex::test {

TEST_CASE("thin-plate fits interpolate their points in 2D and 3D", "[solve]") {
  for (int dims : {2, 3}) {
    CAPTURE(dims);
    Rng rng(7);
    std::vector<double> p, v;
    for (int i = 0; i < 60; ++i) {
      for (int d = 0; d < dims; ++d) p.push_back(rng.uniformDouble());
      v.push_back(rng.uniformDouble());
    }
    const solve::ThinPlate tp = solve::fitThinPlate(p, v, dims);
    REQUIRE(tp.centres() == 60);
    double worst = 0;
    for (int i = 0; i < 60; ++i) worst = std::max(worst, std::abs(tp.eval(&p[std::size_t(i * dims)]) - v[std::size_t(i)]));
    CHECK(worst < 1e-7);  // tolerance: the dense LU's rounding
    // An affine function is reproduced everywhere (the kernel weights vanish).
    std::vector<double> a;
    for (int i = 0; i < 60; ++i) {
      const double* q = &p[std::size_t(i * dims)];
      a.push_back(1.0 + 2.0 * q[0] - 3.0 * q[1] + (dims == 3 ? 0.5 * q[2] : 0.0));
    }
    const solve::ThinPlate lin = solve::fitThinPlate(p, a, dims);
    double worst_lin = 0;
    for (int k = 0; k < 50; ++k) {
      double q[3] = {rng.uniformDouble() * 2 - 0.5, rng.uniformDouble() * 2 - 0.5, rng.uniformDouble()};
      const double want = 1.0 + 2.0 * q[0] - 3.0 * q[1] + (dims == 3 ? 0.5 * q[2] : 0.0);
      worst_lin = std::max(worst_lin, std::abs(lin.eval(q) - want));
    }
    CHECK(worst_lin < 1e-6);
  }
}

TEST_CASE("a subsampled thin-plate fit follows a smooth function", "[solve]") {
  Rng rng(3);
  std::vector<double> p, v;
  for (int i = 0; i < 4000; ++i) {
    const double x = rng.uniformDouble(), y = rng.uniformDouble(), z = rng.uniformDouble();
    p.insert(p.end(), {x, y, z});
    v.push_back(std::sqrt(x * x + y * y + z * z));
  }
  solve::ThinPlateOptions o;
  o.max_points = 400;
  const solve::ThinPlate tp = solve::fitThinPlate(p, v, 3, o);
  CHECK(tp.centres() == 400);
  double worst = 0;
  for (int k = 0; k < 200; ++k) {
    const double q[3] = {0.1 + 0.8 * rng.uniformDouble(), 0.1 + 0.8 * rng.uniformDouble(), 0.1 + 0.8 * rng.uniformDouble()};
    worst = std::max(worst, std::abs(tp.eval(q) - std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])));
  }
  CAPTURE(worst);
  CHECK(worst < 0.01);
}

TEST_CASE("thin-plate inputs and options are checked", "[solve]") {
  CHECK_THROWS_AS(solve::fitThinPlate({0, 0, 1, 1}, {0, 1}, 4), InvalidArgument);
  CHECK_THROWS_AS(solve::fitThinPlate({0, 0, 1}, {0, 1}, 2), InvalidInput);
  CHECK_THROWS_AS(solve::fitThinPlate({0, 0, 1, NAN}, {0, 1}, 2), InvalidInput);
  CHECK_THROWS_AS(solve::fitThinPlate({0, 0, 1, 1}, {0, 1}, 2), InvalidInput);  // too few distinct points
  // Collinear points with different values: the affine part is undetermined.
  CHECK_THROWS_AS(solve::fitThinPlate({0, 0, 1, 1, 2, 2, 3, 3}, {0, 1, 0, 1}, 2), Error);
  // A constant fits any points, even one.
  const solve::ThinPlate c = solve::fitThinPlate({0.5, 0.5}, {2.0}, 2);
  CHECK(c.eval({9.0, -3.0}) == Approx(2.0));
  solve::ThinPlateOptions o;
  o.max_points = 2;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
  o.max_points = 100;
  o.regularization = -1;
  CHECK_THROWS_AS(o.check(), InvalidArgument);
}

}  // namespace retex::test
