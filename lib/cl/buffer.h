#pragma once
// RAII device buffer (released with the last copy, like cl::Buffer) that knows its
// size and its Context. Allocation is checked against the device's limits first, so
// a too-large request is a clear retex::OutOfMemory, not a driver crash.
#include <cstddef>

#include "cl/context.h"

namespace retex::cl {

class Buffer {
 public:
  Buffer() = default;
  Buffer(Context& ctx, std::size_t bytes, cl_mem_flags flags = CL_MEM_READ_WRITE);

  std::size_t bytes() const { return bytes_; }
  bool empty() const { return bytes_ == 0; }
  const ::cl::Buffer& get() const { return buffer_; }
  Context& context() const;

  void write(const void* src, std::size_t bytes, std::size_t offset = 0);       // blocking
  void read(void* dst, std::size_t bytes, std::size_t offset = 0) const;        // blocking
  void fillZero();
  void copyFrom(const Buffer& other);  // same size required

 private:
  Context* ctx_ = nullptr;
  ::cl::Buffer buffer_;
  std::size_t bytes_ = 0;
};

}  // namespace retex::cl
