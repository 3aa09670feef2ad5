include_guard(GLOBAL)
# retex_embed_kernels(OUT_VAR ROOT): globs ROOT/**/*.cl and *.clh and generates a
# .cpp with every kernel's include-resolved source and hash (see lib/cl/embed_tool.cpp).
function(retex_embed_kernels out_var root)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${root}/*.cl ${root}/*.clh)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_kernels.cpp)
  add_custom_command(OUTPUT ${out}
    COMMAND retex-embed kernels ${out} ${root} ${sources}
    DEPENDS retex-embed ${sources}
    COMMENT "Embedding OpenCL kernels"
    VERBATIM)
  set(${out_var} ${out} PARENT_SCOPE)
endfunction()

# retex_embed_blobs(OUT_VAR NAMESPACE ROOT files...): raw files as NAMESPACE::kBlobs.
function(retex_embed_blobs out_var ns root)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_${out_var}.cpp)
  add_custom_command(OUTPUT ${out}
    COMMAND retex-embed blobs ${out} ${ns} ${root} ${ARGN}
    DEPENDS retex-embed ${ARGN}
    COMMENT "Embedding ${out_var}"
    VERBATIM)
  set(${out_var} ${out} PARENT_SCOPE)
endfunction()
