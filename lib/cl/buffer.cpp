#include "cl/buffer.h"

namespace retex::cl {

Buffer::Buffer(Context& ctx, std::size_t bytes, cl_mem_flags flags) : ctx_(&ctx), bytes_(bytes) {
  RETEX_CHECK(bytes > 0, "cannot allocate a zero-size device buffer");
  const auto& info = ctx.info();
  if (bytes > info.max_alloc || bytes > info.global_mem)
    throw OutOfMemory(fmt::format("device buffer of {:.1f} MiB exceeds the device's limit of {:.1f} MiB per "
                                  "allocation ({:.1f} MiB total) on {}",
                                  bytes / 1048576.0, info.max_alloc / 1048576.0, info.global_mem / 1048576.0,
                                  info.name));
  cl_int err = CL_SUCCESS;
  buffer_ = ::cl::Buffer(ctx.context(), flags, bytes, nullptr, &err);
  check(err, "clCreateBuffer");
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

}  // namespace retex::cl
