# Google Benchmark programs, one per benchmarks/*_benchmark.cpp. References
# (SLICOT) are linked only here and in tests, never into Kestrel's libraries.
file(GLOB KESTREL_BENCHMARK_SOURCES CONFIGURE_DEPENDS *_benchmark.cpp)
foreach(source ${KESTREL_BENCHMARK_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(kestrel_${name} ${source})
  target_link_libraries(kestrel_${name} PRIVATE kestrel_lti kestrel_lapack benchmark::benchmark
                        kestrel_options)
  if(KESTREL_HAVE_SLICOT)
    target_link_libraries(kestrel_${name} PRIVATE kestrel_slicot_reference)
  endif()
  if(name STREQUAL "w1_fit_benchmark" AND TARGET kestrel_weights)
    target_link_libraries(kestrel_${name} PRIVATE kestrel_weights)
  endif()
  if(name STREQUAL "sparse_benchmark")
    get_filename_component(shared_dir ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
    target_compile_definitions(kestrel_${name} PRIVATE KESTREL_SHARED_DIR="${shared_dir}")
  endif()
endforeach()
# The Riccati benchmark uses the CAREX / DAREX generators and the shared harness.
if(TARGET kestrel_riccati_benchmark)
  target_link_libraries(kestrel_riccati_benchmark PRIVATE kestrel_riccati_benchmarks)
endif()
