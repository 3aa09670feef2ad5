# Build-time embedder (plain C++): kernels/**/*.cl with includes resolved, and blobs.
add_executable(retex-embed embed_tool.cpp kernel_source.cpp)
target_include_directories(retex-embed PRIVATE ${PROJECT_SOURCE_DIR}/lib)
retex_warnings(retex-embed)

retex_embed_kernels(RETEX_EMBEDDED_KERNELS ${RETEX_KERNEL_SOURCE_DIR})

add_library(retex_cl
  buffer.cpp
  context.cpp
  device.cpp
  device_image.cpp
  error.cpp
  kernel_source.cpp
  kernels.cpp
  program_cache.cpp
  ${RETEX_EMBEDDED_KERNELS})
target_include_directories(retex_cl PUBLIC ${PROJECT_SOURCE_DIR}/lib ${OpenCV_INCLUDE_DIRS})
target_link_libraries(retex_cl PUBLIC retex_core OpenCL::OpenCL opencv_core)
target_compile_definitions(retex_cl PUBLIC CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120)
retex_warnings(retex_cl)
