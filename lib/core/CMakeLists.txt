add_library(retex_core
  error.cpp
  fs.cpp
  parse.cpp
  interrupt.cpp
  memory.cpp
  log.cpp
  progress.cpp
  rng.cpp
  summary.cpp)
target_include_directories(retex_core PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(retex_core PUBLIC spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(retex_core PUBLIC RETEX_VERSION="${PROJECT_VERSION}")
retex_warnings(retex_core)
