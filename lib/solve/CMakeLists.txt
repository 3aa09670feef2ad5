# Multigrid Poisson solver (kernels/solve/multigrid.cl is embedded with every kernel by lib/cl).
add_library(retex_solve
  multigrid.cpp multigrid_ref.cpp multigrid_setup.cpp)
target_link_libraries(retex_solve PUBLIC retex_cl Eigen3::Eigen opencv_imgproc)
retex_warnings(retex_solve)
# The twin reproduces the kernels' float sums: no fused multiply-add.
set_source_files_properties(multigrid_ref.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# Thin-plate RBF interpolation (Eigen dense; volume control maps and flow fields).
target_sources(retex_solve PRIVATE thin_plate.cpp)
