# lib/batch: manifests, resumable runs, per-job records, the report, MPI work distribution
# (docs/batch.md). Above the pipelines: it runs `retex` commands, it does not call them.
add_library(retex_batch manifest.cpp store.cpp run.cpp mpi.cpp)
target_include_directories(retex_batch PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(retex_batch PUBLIC retex_core PRIVATE retex_io opencv_imgproc)
retex_warnings(retex_batch)
# The MPI distribution (mpirun / srun) only when OpenMPI is found (Debian openmpi-bin libopenmpi-dev).
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  target_link_libraries(retex_batch PRIVATE MPI::MPI_CXX)
  target_compile_definitions(retex_batch PRIVATE RETEX_HAVE_MPI=1)
endif()
