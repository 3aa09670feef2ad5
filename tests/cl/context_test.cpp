#include <cstdlib>
#include <fstream>

#include "cl/buffer.h"
#include "cl/device_image.h"
#include "cl/kernel_source.h"
#include "support/cl_support.h"
#include "support/test_support.h"

namespace retex::test {

namespace {
// Each work item adds 1 to its pixel; items outside the image must not write anywhere.
const char* kTouch = R"CL(
__kernel void touch(__global float* img, int w, int h) {
  int x = get_global_id(0), y = get_global_id(1);
  if (x >= w || y >= h) return;
  img[(size_t)y * w + x] += 1.0f + (float)(y * w + x) * 0.0f;
}
)CL";
}  // namespace

TEST_CASE("launch rounds the global size up and bounds-checked kernels touch each pixel once", "[cl][kernel]") {
  auto& ctx = testContext();
  auto prog = ctx.programFromSource("test/touch", kTouch, cl::contentHash(kTouch));
  auto k = ctx.kernel(prog, "touch");
  for (cv::Size s : oddSizes()) {
    CAPTURE(s.width, s.height, ctx.info().name);
    // A guard band after the image catches writes past the end.
    cl::Buffer buf(ctx, (s.area() + 4096) * sizeof(float));
    buf.fillZero();
    ctx.run(k, {size_t(s.width), size_t(s.height)}, buf, s.width, s.height);
    std::vector<float> host(s.area() + 4096);
    buf.read(host.data(), host.size() * sizeof(float));
    int wrong = 0;
    for (int i = 0; i < s.area(); ++i) wrong += host[i] != 1.0f;
    for (size_t i = s.area(); i < host.size(); ++i) wrong += host[i] != 0.0f;
    CHECK(wrong == 0);
  }
}

TEST_CASE("DeviceImage round-trips 1-4 channel images of every depth", "[cl]") {
  auto& ctx = testContext();
  for (int ch = 1; ch <= 4; ++ch) {
    CAPTURE(ch);
    cv::Mat f = randomImage({13, 7}, ch, ch);
    auto img = cl::DeviceImage::upload(ctx, f);
    CHECK(img.width() == 13);
    CHECK(img.height() == 7);
    CHECK(img.channels() == ch);
    CHECK(img.bytes() == 13 * 7 * ch * sizeof(float));
    CHECK(maxAbsDiff(img.download(), f) == 0.0);
    cv::Mat u8;
    f.convertTo(u8, CV_8U, 255.0);
    cv::Mat back = cl::DeviceImage::upload(ctx, u8).download();
    cv::Mat expect;
    u8.convertTo(expect, CV_32F, 1.0 / 255.0);
    CHECK(maxAbsDiff(back, expect) < 1e-6);
  }
  cv::Mat roi = randomImage({20, 20}, 3, 1)(cv::Rect(3, 4, 9, 5));  // non-contiguous view
  CHECK(maxAbsDiff(cl::DeviceImage::upload(ctx, roi).download(), roi) == 0.0);
  CHECK_THROWS_AS(cl::DeviceImage::upload(ctx, cv::Mat()), InvalidInput);
  CHECK_THROWS_AS(cl::DeviceImage::upload(ctx, cv::Mat(2, 2, CV_32FC(5))), InvalidInput);
  CHECK_THROWS_AS(cl::DeviceImage(ctx, 0, 4, 1), InvalidInput);
}

TEST_CASE("device memory: live bytes are counted and checked against RETEX_DEVICE_MEM_LIMIT", "[cl][hardening]") {
  auto& ctx = testContext();
  const std::uint64_t base = ctx.liveBytes();
  {
    cl::Buffer a(ctx, 1000);
    cl::Buffer copy = a;  // shares the allocation: counted once
    CHECK(ctx.liveBytes() == base + 1000);
  }
  CHECK(ctx.liveBytes() == base);
  ::setenv("RETEX_DEVICE_MEM_LIMIT", "64K", 1);
  std::string bound;
  CHECK(ctx.memoryLimit(&bound) == 64u << 10);
  CHECK(bound == "RETEX_DEVICE_MEM_LIMIT");
  {
    cl::Buffer a(ctx, 40 << 10);
    try {
      cl::Buffer b(ctx, 40 << 10);  // 80 KiB in all
      FAIL("expected OutOfMemory");
    } catch (const OutOfMemory& e) {
      const std::string w = e.what();
      CHECK(w.find("needs 40.0 KiB of device memory") != std::string::npos);
      CHECK(w.find("in use") != std::string::npos);
      CHECK(w.find("RETEX_DEVICE_MEM_LIMIT") != std::string::npos);
    }
  }
  cl::Buffer again(ctx, 40 << 10);  // the first one was released
  ::unsetenv("RETEX_DEVICE_MEM_LIMIT");
}

TEST_CASE("an allocation beyond the device's limit is a clear OutOfMemory", "[cl]") {
  auto& ctx = testContext();
  std::size_t too_big = ctx.info().max_alloc + 1;
  try {
    cl::Buffer b(ctx, too_big);
    FAIL("expected OutOfMemory");
  } catch (const OutOfMemory& e) {
    CHECK(std::string(e.what()).find("exceeds the device's limit") != std::string::npos);
    CHECK(exitCodeFor(e) == 1);
  }
  CHECK_THROWS_AS(cl::Buffer(ctx, 0), Error);
  cl::Buffer small(ctx, 16);
  float four[4] = {1, 2, 3, 4};
  CHECK_THROWS_AS(small.write(four, 32), Error);  // overrun caught on the host
}

TEST_CASE("BufferPool hands back held buffers of the same size and respects its capacity", "[cl]") {
  auto& ctx = testContext();
  cl::BufferPool pool(1000);
  cl::Buffer a = pool.take(ctx, 400);
  const cl_mem a_mem = a.get()();
  pool.give(a);
  CHECK(pool.heldBytes() == 400);
  CHECK(pool.heldBuffers() == 1);
  // another size or other flags: a new buffer; the held one stays
  cl::Buffer b = pool.take(ctx, 404);
  CHECK(b.get()() != a_mem);
  cl::Buffer ro = pool.take(ctx, 400, CL_MEM_READ_ONLY);
  CHECK(ro.get()() != a_mem);
  CHECK(pool.heldBuffers() == 1);
  // the same size: the held buffer itself, usable
  cl::Buffer c = pool.take(ctx, 400);
  CHECK(c.get()() == a_mem);
  CHECK(pool.heldBytes() == 0);
  float v[100];
  for (int i = 0; i < 100; ++i) v[i] = float(i);
  c.write(v, sizeof v);
  float back[100] = {};
  c.read(back, sizeof back);
  CHECK(back[99] == 99.f);
  // beyond the capacity: dropped, not held
  pool.give(c);
  pool.give(b);
  CHECK(pool.heldBytes() == 804);
  pool.give(ro);  // 1204 > 1000
  CHECK(pool.heldBytes() == 804);
  CHECK(pool.heldBuffers() == 2);
  pool.give(cl::Buffer());  // an empty handle is ignored
  CHECK(pool.heldBuffers() == 2);
  pool.clear();
  CHECK(pool.heldBytes() == 0);
  CHECK(pool.heldBuffers() == 0);
}

TEST_CASE("kernel(): cached kernels, unknown function names are clear errors", "[cl][kernel]") {
  auto& ctx = testContext();
  auto k1 = ctx.kernel("imgproc/pyramid", "pyr_down_rows", {{"CH", "1"}});
  auto k2 = ctx.kernel("imgproc/pyramid", "pyr_down_rows", {{"CH", "1"}});
  CHECK(k1() == k2());
  CHECK_THROWS_WITH(ctx.kernel("imgproc/pyramid", "no_such_fn", {{"CH", "1"}}),
                    Catch::Contains("kernel function 'no_such_fn' not found"));
  CHECK(cl::buildOptions({{"B", "2"}, {"A", ""}}) == "-cl-std=CL1.2 -DA -DB=2");
}

TEST_CASE("RETEX_KERNEL_DIR loads kernels from disk instead of the embedded copy", "[cl][kernel]") {
  auto& ctx = testContext();
  auto dir = freshTempDir("kdir");
  std::filesystem::create_directories(dir / "common");
  std::filesystem::create_directories(dir / "imgproc");
  std::ofstream(dir / "common/v.clh") << "#define VALUE 42.0f\n";
  std::ofstream(dir / "imgproc/pyramid.cl")
      << "#include \"common/v.clh\"\n__kernel void pyr_down(__global float* a) { if (get_global_id(0) == 0) a[0] = VALUE; }\n";
  ::setenv("RETEX_KERNEL_DIR", dir.c_str(), 1);
  cl::Buffer buf(ctx, sizeof(float));
  try {
    auto k = ctx.kernel("imgproc/pyramid", "pyr_down", {{"CH", "1"}});
    ctx.run(k, {1, 1}, buf);
    float v = 0;
    buf.read(&v, sizeof(v));
    CHECK(v == 42.0f);
    CHECK_THROWS_WITH(ctx.kernel("imgproc/color", "rgb_to_lab"), Catch::Contains("RETEX_KERNEL_DIR"));
  } catch (...) {
    ::unsetenv("RETEX_KERNEL_DIR");
    throw;
  }
  ::unsetenv("RETEX_KERNEL_DIR");
  // Back to the embedded kernel.
  auto k = ctx.kernel("imgproc/pyramid", "pyr_down_rows", {{"CH", "1"}});
  std::string name;
  k.getInfo(CL_KERNEL_FUNCTION_NAME, &name);
  CHECK(name.find("pyr_down_rows") == 0);
}

TEST_CASE("the profiler records per-kernel event times", "[cl][kernel]") {
  auto& ctx = testContext();
  ctx.profiler().setEnabled(true);
  cl::Buffer buf(ctx, 64 * sizeof(float));
  auto prog = ctx.programFromSource("test/touch", kTouch, cl::contentHash(kTouch));
  auto k = ctx.kernel(prog, "touch");
  for (int i = 0; i < 3; ++i) ctx.run(k, {8, 8}, buf, 8, 8);
  ctx.finish();
  auto totals = ctx.profiler().totals();
  ctx.profiler().setEnabled(false);
  REQUIRE(totals.count("touch") == 1);
  CHECK(totals.at("touch").calls >= 3);
  CHECK(totals.at("touch").total_ms >= 0.0);
  CHECK(ctx.profiler().report().find("touch") != std::string::npos);
}

}  // namespace retex::test
