include(GoogleTest)

# ../shared holds public benchmark data; tests that need it skip when it is absent.
get_filename_component(KESTREL_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)

# One GoogleTest executable per floor: tests/<floor>/*.cpp.
function(kestrel_test_suite name dir)
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources} support/test_support.cpp)
  target_include_directories(${name} PRIVATE support)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main GTest::gmock kestrel_options)
  target_compile_definitions(${name} PRIVATE
    KESTREL_SHARED_DIR="${KESTREL_SHARED_DIR}"
    KESTREL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    KESTREL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    KESTREL_CLI_PATH="$<TARGET_FILE:kestrel>"
    KESTREL_CXX_COMPILER="${CMAKE_CXX_COMPILER}")
  if(KESTREL_HAVE_SLICOT)
    target_link_libraries(${name} PRIVATE kestrel_slicot_reference)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

kestrel_test_suite(kestrel_base_tests base kestrel_base)
kestrel_test_suite(kestrel_solvers_tests solvers kestrel_solvers kestrel_riccati_benchmarks kestrel_lapack)
# White-box tests of private kernels (tests/solvers/low_rank_range_test.cpp).
if(TARGET kestrel_solvers_tests)
  target_include_directories(kestrel_solvers_tests PRIVATE ${PROJECT_SOURCE_DIR}/solvers/src)
endif()
kestrel_test_suite(kestrel_lti_tests lib kestrel_lti kestrel_lapack PkgConfig::MATIO)
if(TARGET kestrel_weights)
  kestrel_test_suite(kestrel_weights_tests weights kestrel_weights PkgConfig::MATIO)
endif()
if(TARGET kestrel_dualstage)
  kestrel_test_suite(kestrel_dualstage_tests dualstage kestrel_dualstage kestrel_generated_isp)
  target_compile_definitions(kestrel_dualstage_tests PRIVATE
    KESTREL_GENERATED_DIR="$<TARGET_PROPERTY:kestrel_generated_isp,BINARY_DIR>")
endif()
if(TARGET kestrel_design)
  kestrel_test_suite(kestrel_design_tests design kestrel_design)
endif()
kestrel_test_suite(kestrel_campaign_tests campaign kestrel_campaign)
kestrel_test_suite(kestrel_cli_tests cli kestrel_lti PkgConfig::MATIO)
if(TARGET kestrel_cli_tests)
  add_dependencies(kestrel_cli_tests kestrel)
  # The report screenshot test decodes Chromium's PNG (libpng's simplified API).
  find_package(PNG)
  if(PNG_FOUND)
    target_link_libraries(kestrel_cli_tests PRIVATE PNG::PNG)
    target_compile_definitions(kestrel_cli_tests PRIVATE KESTREL_HAVE_PNG=1)
  endif()
  # The MPI campaign tests run `mpirun --oversubscribe` on this machine; they skip without it.
  if(KESTREL_WITH_MPI)
    target_compile_definitions(kestrel_cli_tests PRIVATE KESTREL_MPIRUN="${MPIEXEC_EXECUTABLE}")
  else()
    target_compile_definitions(kestrel_cli_tests PRIVATE KESTREL_MPIRUN="")
  endif()
endif()

# The installed tree as a consumer sees it: cmake --install into the build directory, then a
# small project built against it with find_package(Kestrel) and with pkg-config.
add_test(NAME install.consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
          -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-consumer -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
          -DCXX=${CMAKE_CXX_COMPILER} -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
          -DPKG_CONFIG=${PKG_CONFIG_EXECUTABLE} -DGENERATOR=${CMAKE_GENERATOR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer_test.cmake)
set_tests_properties(install.consumer PROPERTIES TIMEOUT 300 LABELS install)
