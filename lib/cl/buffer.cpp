#include "cl/buffer.h"

#include <algorithm>
#include <cstdlib>

#include "core/memory.h"

namespace retex::cl {

Buffer::Buffer(Context& ctx, std::size_t bytes, cl_mem_flags flags) : ctx_(&ctx), bytes_(bytes), flags_(flags) {
  RETEX_CHECK(bytes > 0, "cannot allocate a zero-size device buffer");
  const auto& info = ctx.info();
  const std::uint64_t max_alloc = std::min<std::uint64_t>(info.max_alloc, info.global_mem);
  if (bytes > max_alloc)
    throw OutOfMemory(fmt::format("device buffer of {} exceeds the device's limit of {} per allocation ({} total) on {}",
                                  formatBytes(bytes), formatBytes(info.max_alloc), formatBytes(info.global_mem),
                                  info.name));
  // The running total against the memory limit (host memory on a CPU device); small
  // buffers skip the /proc reads of the host check.
  if (bytes >= (std::size_t(16) << 20) || std::getenv("RETEX_DEVICE_MEM_LIMIT"))
    ctx.checkMemory(bytes, fmt::format("a device buffer of {}", formatBytes(bytes)));
  cl_int err = CL_SUCCESS;
  buffer_ = ::cl::Buffer(ctx.context(), flags, bytes, nullptr, &err);
  check(err, "clCreateBuffer");
  auto live = ctx.liveCounter();
  live->fetch_add(bytes);
  tracked_ = std::shared_ptr<void>(nullptr, [live, bytes](void*) { live->fetch_sub(bytes); });
}

Context& Buffer::context() const {
  RETEX_CHECK(ctx_ != nullptr, "use of an unallocated device buffer");
  return *ctx_;
}

void Buffer::write(const void* src, std::size_t bytes, std::size_t offset) {
  RETEX_CHECK(offset + bytes <= bytes_, "buffer write of {} bytes at {} overruns {} bytes", bytes, offset, bytes_);
  check(context().queue().enqueueWriteBuffer(buffer_, CL_TRUE, offset, bytes, src), "clEnqueueWriteBuffer");
}

void Buffer::read(void* dst, std::size_t bytes, std::size_t offset) const {
  RETEX_CHECK(offset + bytes <= bytes_, "buffer read of {} bytes at {} overruns {} bytes", bytes, offset, bytes_);
  check(context().queue().enqueueReadBuffer(buffer_, CL_TRUE, offset, bytes, dst), "clEnqueueReadBuffer");
}

void Buffer::fillZero() {
  const cl_uchar zero = 0;
  check(context().queue().enqueueFillBuffer(buffer_, zero, 0, bytes_), "clEnqueueFillBuffer");
}

void Buffer::copyFrom(const Buffer& other) {
  RETEX_CHECK(other.bytes_ == bytes_, "buffer copy between sizes {} and {}", other.bytes_, bytes_);
  check(context().queue().enqueueCopyBuffer(other.buffer_, buffer_, 0, 0, bytes_), "clEnqueueCopyBuffer");
}

Buffer BufferPool::take(Context& ctx, std::size_t bytes, cl_mem_flags flags) {
  const auto it = free_.find(Key{&ctx, flags, bytes});
  if (it == free_.end()) return Buffer(ctx, bytes, flags);
  Buffer b = std::move(it->second);
  free_.erase(it);
  held_ -= bytes;
  return b;
}

void BufferPool::give(Buffer buffer) {
  if (buffer.empty() || held_ + buffer.bytes() > capacity_) return;  // dropped: released with its last copy
  held_ += buffer.bytes();
  const Key key{&buffer.context(), buffer.flags(), buffer.bytes()};
  free_.emplace(key, std::move(buffer));
}

void BufferPool::clear() {
  free_.clear();
  held_ = 0;
}

}  // namespace retex::cl
