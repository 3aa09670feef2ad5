#pragma once
// OpenCL errors carry the error's name (CL_OUT_OF_RESOURCES), the failing call and
// its file:line. Allocation failures become retex::OutOfMemory.
#include <source_location>
#include <string>
#include <string_view>

#include "cl/opencl.h"
#include "core/error.h"

namespace retex::cl {

// "CL_INVALID_VALUE" etc.; "CL_UNKNOWN_ERROR(<code>)" for codes outside the 1.2 set.
std::string errorName(cl_int code);

// An OpenCL call failed. message: "<call> failed: <CL_NAME> at file:line".
class ClError : public Error {
 public:
  ClError(cl_int code, const std::string& call, SourceLocation loc = SourceLocation::current());
  cl_int code() const { return code_; }

 private:
  cl_int code_;
};

// A program failed to compile; the message carries the kernel name, defines and build log.
class BuildError : public Error {
 public:
  BuildError(const std::string& kernel, const std::string& options, const std::string& log);
  const std::string& buildLog() const { return log_; }

 private:
  std::string log_;
};

// No OpenCL platform/device at all (runtime problem, exit 1).
class NoDeviceError : public Error {
 public:
  using Error::Error;
};

// Throws ClError (or OutOfMemory for allocation failures) when `code` != CL_SUCCESS.
// Test hook: RETEX_TEST_CL_FAULT="<call>:<CL_ERROR_NAME>[:<n>]" makes the n-th (default:
// the first) check of a call whose name starts with <call> fail with that error (after the
// call really ran), so every device-fault path can be exercised on any device.
void check(cl_int code, const char* call, SourceLocation loc = SourceLocation::current());
// True when RETEX_TEST_CL_FAULT names `call` (callers that skip check() on success use it).
bool faultArmed(std::string_view call);

}  // namespace retex::cl
