# The fuzz targets, one per reader. With KESTREL_BUILD_FUZZERS (preset "fuzz", clang) each
# is a libFuzzer program fuzz_<target> (scripts/fuzz.sh runs them with time and memory limits);
# with the tests each is also a replay_<target> program, built with the normal compiler, that
# ctest runs over fuzz/corpus/<target>/ (seeds and crash reproducers). A reader may only reject
# input with InvalidInput.
set(KESTREL_FUZZ_TARGETS "")
# kestrel_fuzz_target(<name> SOURCES <files> LIBRARIES <targets>)
function(kestrel_fuzz_target name)
  cmake_parse_arguments(FUZZ "" "" "SOURCES;LIBRARIES" ${ARGN})
  set(KESTREL_FUZZ_TARGETS ${KESTREL_FUZZ_TARGETS} ${name} PARENT_SCOPE)
  set(programs "")
  if(KESTREL_BUILD_FUZZERS)
    add_executable(fuzz_${name} ${FUZZ_SOURCES})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    list(APPEND programs fuzz_${name})
  endif()
  if(KESTREL_BUILD_TESTS)
    add_executable(replay_${name} ${FUZZ_SOURCES} replay_main.cpp)
    target_link_libraries(replay_${name} PRIVATE kestrel_options)
    add_test(NAME fuzz_corpus_${name}
             COMMAND replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz_corpus_${name} PROPERTIES TIMEOUT 120)
    list(APPEND programs replay_${name})
  endif()
  foreach(program ${programs})
    target_link_libraries(${program} PRIVATE ${FUZZ_LIBRARIES})
    target_include_directories(${program} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                               ${PROJECT_SOURCE_DIR}/apps/kestrel)
  endforeach()
endfunction()

if(KESTREL_BUILD_FUZZERS AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "KESTREL_BUILD_FUZZERS needs clang (cmake --preset fuzz)")
endif()

kestrel_fuzz_target(model_json SOURCES fuzz_model_json.cpp LIBRARIES kestrel_lti)
kestrel_fuzz_target(matrix_market SOURCES fuzz_matrix_market.cpp LIBRARIES kestrel_lti)
kestrel_fuzz_target(csv_table SOURCES fuzz_csv_table.cpp LIBRARIES kestrel_lti)
kestrel_fuzz_target(sparse_json SOURCES fuzz_sparse_json.cpp LIBRARIES kestrel_lti)
kestrel_fuzz_target(mat_file SOURCES fuzz_mat_file.cpp LIBRARIES kestrel_lti PkgConfig::MATIO)
kestrel_fuzz_target(mat_sparse SOURCES fuzz_mat_sparse.cpp LIBRARIES kestrel_lti)
kestrel_fuzz_target(frf_csv SOURCES fuzz_frf_csv.cpp LIBRARIES kestrel_weights)
kestrel_fuzz_target(uff58 SOURCES fuzz_uff58.cpp LIBRARIES kestrel_weights)
kestrel_fuzz_target(mat_frf SOURCES fuzz_mat_frf.cpp LIBRARIES kestrel_weights)
kestrel_fuzz_target(riccati_problem LIBRARIES kestrel_lti SOURCES fuzz_riccati_problem.cpp
                    ${PROJECT_SOURCE_DIR}/apps/kestrel/riccati_problem.cpp)
foreach(format json yaml toml)
  kestrel_fuzz_target(config_${format} SOURCES fuzz_config.cpp LIBRARIES kestrel_dualstage)
  foreach(prefix fuzz replay)
    if(TARGET ${prefix}_config_${format})
      target_compile_definitions(${prefix}_config_${format} PRIVATE KESTREL_FUZZ_FORMAT=${format})
    endif()
  endforeach()
endforeach()
kestrel_fuzz_target(design_json SOURCES fuzz_design_json.cpp LIBRARIES kestrel_dualstage)
kestrel_fuzz_target(journal SOURCES fuzz_journal.cpp LIBRARIES kestrel_dualstage kestrel_campaign)

# scripts/fuzz.sh reads the list of targets from here.
file(WRITE ${CMAKE_BINARY_DIR}/fuzz_targets.txt "${KESTREL_FUZZ_TARGETS}")
