#include "cl/device.h"
#include "cl/error.h"
#include "support/test_support.h"

namespace retex::test {

TEST_CASE("listDevices finds at least one device with sane properties", "[cl]") {
  auto devices = cl::listDevices();
  REQUIRE_FALSE(devices.empty());
  for (const auto& d : devices) {
    CAPTURE(d.label());
    CHECK_FALSE(d.name.empty());
    CHECK(d.compute_units >= 1);
    CHECK(d.global_mem > 0);
    CHECK(d.max_alloc > 0);
    CHECK(d.opencl_c_version.find("OpenCL C") != std::string::npos);
  }
}

TEST_CASE("selectDevice: auto, type, P:D, substring", "[cl]") {
  auto devices = cl::listDevices();
  const auto& first = devices.front();
  CHECK(cl::selectDevice(devices, "auto").id() == cl::selectDevice(devices, "AUTO").id());
  CHECK(cl::selectDevice(devices, first.id()).name == first.name);
  std::string sub = first.name.substr(0, std::min<size_t>(6, first.name.size()));
  CHECK(cl::selectDevice(devices, sub).id() == first.id());
  bool has_gpu = false, has_cpu = false;
  for (const auto& d : devices) {
    has_gpu |= d.type == "GPU";
    has_cpu |= d.type == "CPU";
  }
  if (has_gpu) CHECK(cl::selectDevice(devices, "auto").type == "GPU");
  if (!has_gpu && has_cpu) CHECK(cl::selectDevice(devices, "auto").type == "CPU");
  if (has_cpu) CHECK(cl::selectDevice(devices, "cpu").type == "CPU");
}

TEST_CASE("selectDevice without a match is bad input listing the devices", "[cl]") {
  auto devices = cl::listDevices();
  for (std::string spec : {"no-such-device-xyz", "9:9", "accelerator-q"}) {
    CAPTURE(spec);
    try {
      cl::selectDevice(devices, spec, "--device");
      FAIL("expected InvalidInput");
    } catch (const InvalidInput& e) {
      std::string msg = e.what();
      CHECK(msg.find("no OpenCL device matches '" + spec + "' (--device)") != std::string::npos);
      CHECK(msg.find(devices.front().label()) != std::string::npos);
      CHECK(e.subject() == "--device");
    }
  }
}

TEST_CASE("errorName and check() carry the CL error name and call site", "[cl]") {
  CHECK(cl::errorName(CL_INVALID_VALUE) == "CL_INVALID_VALUE");
  CHECK(cl::errorName(CL_OUT_OF_RESOURCES) == "CL_OUT_OF_RESOURCES");
  CHECK(cl::errorName(-12345) == "CL_UNKNOWN_ERROR(-12345)");
  CHECK_NOTHROW(cl::check(CL_SUCCESS, "clFoo"));
  try {
    cl::check(CL_INVALID_KERNEL_ARGS, "clEnqueueNDRangeKernel");
    FAIL("expected ClError");
  } catch (const cl::ClError& e) {
    std::string msg = e.what();
    CHECK(e.code() == CL_INVALID_KERNEL_ARGS);
    CHECK(msg.find("clEnqueueNDRangeKernel failed: CL_INVALID_KERNEL_ARGS at device_test.cpp:") != std::string::npos);
  }
  CHECK_THROWS_AS(cl::check(CL_MEM_OBJECT_ALLOCATION_FAILURE, "clCreateBuffer"), OutOfMemory);
  CHECK_THROWS_AS(cl::check(CL_OUT_OF_HOST_MEMORY, "clCreateBuffer"), OutOfMemory);
  CHECK(exitCodeFor(OutOfMemory("x")) == 1);
}

}  // namespace retex::test
