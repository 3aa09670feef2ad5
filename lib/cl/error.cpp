#include "cl/error.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>

namespace retex::cl {

std::string errorName(cl_int code) {
  switch (code) {
#define RETEX_CL_ERR(x) \
  case x:               \
    return #x;
    RETEX_CL_ERR(CL_SUCCESS)
    RETEX_CL_ERR(CL_DEVICE_NOT_FOUND)
    RETEX_CL_ERR(CL_DEVICE_NOT_AVAILABLE)
    RETEX_CL_ERR(CL_COMPILER_NOT_AVAILABLE)
    RETEX_CL_ERR(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    RETEX_CL_ERR(CL_OUT_OF_RESOURCES)
    RETEX_CL_ERR(CL_OUT_OF_HOST_MEMORY)
    RETEX_CL_ERR(CL_PROFILING_INFO_NOT_AVAILABLE)
    RETEX_CL_ERR(CL_MEM_COPY_OVERLAP)
    RETEX_CL_ERR(CL_IMAGE_FORMAT_MISMATCH)
    RETEX_CL_ERR(CL_IMAGE_FORMAT_NOT_SUPPORTED)
    RETEX_CL_ERR(CL_BUILD_PROGRAM_FAILURE)
    RETEX_CL_ERR(CL_MAP_FAILURE)
    RETEX_CL_ERR(CL_MISALIGNED_SUB_BUFFER_OFFSET)
    RETEX_CL_ERR(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
    RETEX_CL_ERR(CL_COMPILE_PROGRAM_FAILURE)
    RETEX_CL_ERR(CL_LINKER_NOT_AVAILABLE)
    RETEX_CL_ERR(CL_LINK_PROGRAM_FAILURE)
    RETEX_CL_ERR(CL_DEVICE_PARTITION_FAILED)
    RETEX_CL_ERR(CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
    RETEX_CL_ERR(CL_INVALID_VALUE)
    RETEX_CL_ERR(CL_INVALID_DEVICE_TYPE)
    RETEX_CL_ERR(CL_INVALID_PLATFORM)
    RETEX_CL_ERR(CL_INVALID_DEVICE)
    RETEX_CL_ERR(CL_INVALID_CONTEXT)
    RETEX_CL_ERR(CL_INVALID_QUEUE_PROPERTIES)
    RETEX_CL_ERR(CL_INVALID_COMMAND_QUEUE)
    RETEX_CL_ERR(CL_INVALID_HOST_PTR)
    RETEX_CL_ERR(CL_INVALID_MEM_OBJECT)
    RETEX_CL_ERR(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR)
    RETEX_CL_ERR(CL_INVALID_IMAGE_SIZE)
    RETEX_CL_ERR(CL_INVALID_SAMPLER)
    RETEX_CL_ERR(CL_INVALID_BINARY)
    RETEX_CL_ERR(CL_INVALID_BUILD_OPTIONS)
    RETEX_CL_ERR(CL_INVALID_PROGRAM)
    RETEX_CL_ERR(CL_INVALID_PROGRAM_EXECUTABLE)
    RETEX_CL_ERR(CL_INVALID_KERNEL_NAME)
    RETEX_CL_ERR(CL_INVALID_KERNEL_DEFINITION)
    RETEX_CL_ERR(CL_INVALID_KERNEL)
    RETEX_CL_ERR(CL_INVALID_ARG_INDEX)
    RETEX_CL_ERR(CL_INVALID_ARG_VALUE)
    RETEX_CL_ERR(CL_INVALID_ARG_SIZE)
    RETEX_CL_ERR(CL_INVALID_KERNEL_ARGS)
    RETEX_CL_ERR(CL_INVALID_WORK_DIMENSION)
    RETEX_CL_ERR(CL_INVALID_WORK_GROUP_SIZE)
    RETEX_CL_ERR(CL_INVALID_WORK_ITEM_SIZE)
    RETEX_CL_ERR(CL_INVALID_GLOBAL_OFFSET)
    RETEX_CL_ERR(CL_INVALID_EVENT_WAIT_LIST)
    RETEX_CL_ERR(CL_INVALID_EVENT)
    RETEX_CL_ERR(CL_INVALID_OPERATION)
    RETEX_CL_ERR(CL_INVALID_GL_OBJECT)
    RETEX_CL_ERR(CL_INVALID_BUFFER_SIZE)
    RETEX_CL_ERR(CL_INVALID_MIP_LEVEL)
    RETEX_CL_ERR(CL_INVALID_GLOBAL_WORK_SIZE)
    RETEX_CL_ERR(CL_INVALID_PROPERTY)
    RETEX_CL_ERR(CL_INVALID_IMAGE_DESCRIPTOR)
    RETEX_CL_ERR(CL_INVALID_COMPILER_OPTIONS)
    RETEX_CL_ERR(CL_INVALID_LINKER_OPTIONS)
    RETEX_CL_ERR(CL_INVALID_DEVICE_PARTITION_COUNT)
#undef RETEX_CL_ERR
    case -1001:
      return "CL_PLATFORM_NOT_FOUND_KHR";
    default:
      return "CL_UNKNOWN_ERROR(" + std::to_string(code) + ")";
  }
}

static std::string site(const SourceLocation& loc) {
  return std::filesystem::path(loc.file_name()).filename().string() + ":" + std::to_string(loc.line());
}

ClError::ClError(cl_int code, const std::string& call, SourceLocation loc)
    : Error(call + " failed: " + errorName(code) + " at " + site(loc), {}, loc), code_(code) {}

BuildError::BuildError(const std::string& kernel, const std::string& options, const std::string& log)
    : Error("OpenCL program '" + kernel + "' failed to build with options [" + options + "]; build log:\n" + log),
      log_(log) {}

namespace {

struct Fault {
  std::string call;
  cl_int code = CL_SUCCESS;
  long nth = 1;
  std::atomic<long> seen{0};
};

Fault* parseFault() {
  const char* env = std::getenv("RETEX_TEST_CL_FAULT");
  if (!env || !*env) return nullptr;
  std::string text(env);
  auto* f = new Fault;
  const size_t a = text.find(':');
  if (a == std::string::npos) return nullptr;
  f->call = text.substr(0, a);
  std::string name = text.substr(a + 1);
  if (const size_t b = name.find(':'); b != std::string::npos) {
    f->nth = std::max(1L, std::atol(name.c_str() + b + 1));
    name = name.substr(0, b);
  }
  for (cl_int c = 0; c >= -70 && f->code == CL_SUCCESS; --c)
    if (errorName(c) == name) f->code = c;
  if (f->code == CL_SUCCESS) return nullptr;
  return f;
}

Fault* fault() {
  static Fault* f = parseFault();
  return f;
}

}  // namespace

bool faultArmed(std::string_view call) {
  const Fault* f = fault();
  return f && call.substr(0, f->call.size()) == f->call;
}

void check(cl_int code, const char* call, SourceLocation loc) {
  if (code == CL_SUCCESS && faultArmed(call) && ++fault()->seen == fault()->nth) code = fault()->code;
  if (code == CL_SUCCESS) return;
  if (code == CL_MEM_OBJECT_ALLOCATION_FAILURE || code == CL_OUT_OF_HOST_MEMORY ||
      code == CL_OUT_OF_RESOURCES) {
    throw OutOfMemory(std::string(call) + " failed: " + errorName(code) + " at " + site(loc) +
                          " (the device ran out of memory or resources; try a smaller input or another --device)",
                      {}, loc);
  }
  throw ClError(code, call, loc);
}

}  // namespace retex::cl
