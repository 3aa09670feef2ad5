add_executable(retex-bench bench_main.cpp imgproc_bench.cpp)
target_include_directories(retex-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(retex-bench PRIVATE retex_imgproc CLI11::CLI11 opencv_imgproc)
retex_warnings(retex-bench)
