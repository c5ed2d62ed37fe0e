# Riccati benchmark problems (CAREX, DAREX, random stabilizable systems): linked by the tests,
# the benchmark programs and `kestrel bench`, never part of kestrel_solvers itself.
file(GLOB KESTREL_RICCATI_BENCHMARK_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_riccati_benchmarks STATIC ${KESTREL_RICCATI_BENCHMARK_SOURCES})
target_include_directories(kestrel_riccati_benchmarks PUBLIC include)
target_link_libraries(kestrel_riccati_benchmarks PUBLIC kestrel_solvers PRIVATE kestrel_options)
# The source tree's data/ is the last fallback of bundled_data_dir() (data_dir.hpp); the installed
# share/kestrel/data and $KESTREL_DATA come first.
target_compile_definitions(kestrel_riccati_benchmarks PRIVATE
  KESTREL_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
