#pragma once
// RAII device buffer (released with the last copy, like cl::Buffer) that knows its
// size and its Context. Allocation is checked against the device's limits first, so
// a too-large request is a clear retex::OutOfMemory, not a driver crash.
#include <cstddef>
#include <functional>
#include <map>
#include <memory>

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
  cl_mem_flags flags() const { return flags_; }

  void write(const void* src, std::size_t bytes, std::size_t offset = 0);       // blocking
  void read(void* dst, std::size_t bytes, std::size_t offset = 0) const;        // blocking
  void fillZero();
  void copyFrom(const Buffer& other);  // same size required

 private:
  Context* ctx_ = nullptr;
  ::cl::Buffer buffer_;
  std::shared_ptr<void> tracked_;  // counts bytes_ in the Context's live bytes while a copy lives
  std::size_t bytes_ = 0;
  cl_mem_flags flags_ = CL_MEM_READ_WRITE;
};

// Device buffers kept between calls that need the same sizes (the u and v solves of one
// retexturing, successive frames or shapes): take() hands out a held buffer of exactly `bytes`
// from the same Context, or allocates one; give() keeps a buffer for the next take(). A fresh
// buffer costs the allocation and, on a CPU device, a page fault per page at its first touch
// (a 2048^2 multigrid solve allocates ~180 MB). Contents of a taken buffer are undefined, as
// for a new one. At most `capacity` bytes are held; give() drops what would exceed it.
// Not thread-safe.
class BufferPool {
 public:
  explicit BufferPool(std::size_t capacity = std::size_t(1) << 30) : capacity_(capacity) {}
  Buffer take(Context& ctx, std::size_t bytes, cl_mem_flags flags = CL_MEM_READ_WRITE);
  void give(Buffer buffer);
  std::size_t heldBytes() const { return held_; }
  std::size_t heldBuffers() const { return free_.size(); }
  void clear();

 private:
  struct Key {
    const Context* ctx;
    cl_mem_flags flags;
    std::size_t bytes;
    bool operator<(const Key& o) const {
      if (ctx != o.ctx) return std::less<const Context*>()(ctx, o.ctx);
      if (flags != o.flags) return flags < o.flags;
      return bytes < o.bytes;
    }
  };
  std::size_t capacity_;
  std::size_t held_ = 0;
  std::multimap<Key, Buffer> free_;
};

}  // namespace retex::cl
