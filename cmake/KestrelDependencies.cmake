# Finds every dependency; each failure names the Debian package that provides it.
# scripts/install-deps.sh installs all of them.
find_package(PkgConfig QUIET)

macro(kestrel_require found what package)
  if(NOT ${found})
    message(FATAL_ERROR "Kestrel needs ${what}: install the Debian package '${package}' "
                        "(or run scripts/install-deps.sh as root)")
  endif()
endmacro()

find_package(Eigen3 3.4 QUIET NO_MODULE)
kestrel_require(Eigen3_FOUND "Eigen >= 3.4" libeigen3-dev)

set(BLA_VENDOR OpenBLAS)
find_package(BLAS QUIET)
kestrel_require(BLAS_FOUND "OpenBLAS" libopenblas-dev)
find_package(LAPACK QUIET)
kestrel_require(LAPACK_FOUND "LAPACK" "libopenblas-dev liblapack-dev")
find_path(LAPACKE_INCLUDE_DIR lapacke.h)
find_library(LAPACKE_LIBRARY lapacke)
if(LAPACKE_INCLUDE_DIR AND LAPACKE_LIBRARY)
  set(LAPACKE_FOUND TRUE)
endif()
kestrel_require(LAPACKE_FOUND "LAPACKE" liblapacke-dev)
add_library(kestrel_lapack INTERFACE)
target_include_directories(kestrel_lapack INTERFACE ${LAPACKE_INCLUDE_DIR})
target_link_libraries(kestrel_lapack INTERFACE ${LAPACKE_LIBRARY} LAPACK::LAPACK BLAS::BLAS)

set(THREADS_PREFER_PTHREAD_FLAG ON)
find_package(Threads REQUIRED)

# Open MPI (optional): campaigns across ranks, apps/campaign only; without it they run threaded.
set(MPI_CXX_SKIP_MPICXX TRUE)  # the C API only, no libmpi_cxx
find_package(MPI COMPONENTS CXX QUIET)
include(CMakeDependentOption)
cmake_dependent_option(KESTREL_WITH_MPI "Run campaigns across MPI ranks (libopenmpi-dev)" ON
                       "MPI_CXX_FOUND" OFF)

find_package(nlohmann_json 3.10 QUIET)
kestrel_require(nlohmann_json_FOUND "nlohmann/json" nlohmann-json3-dev)
find_package(CLI11 QUIET)
kestrel_require(CLI11_FOUND "CLI11" libcli11-dev)

# Configuration files may also be YAML or TOML (read into the same JSON tree).
find_package(yaml-cpp QUIET)
kestrel_require(yaml-cpp_FOUND "yaml-cpp" libyaml-cpp-dev)
find_package(tomlplusplus QUIET)
kestrel_require(tomlplusplus_FOUND "toml++" libtomlplusplus-dev)
pkg_check_modules(MATIO QUIET IMPORTED_TARGET matio)
kestrel_require(MATIO_FOUND "matio" libmatio-dev)
# zlib: the .mat reader inflates compressed variables once to check them before matio reads.
find_package(ZLIB QUIET)
kestrel_require(ZLIB_FOUND "zlib" zlib1g-dev)
pkg_check_modules(NLOPT QUIET IMPORTED_TARGET nlopt)
kestrel_require(NLOPT_FOUND "NLopt" libnlopt-dev)
pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
kestrel_require(IPOPT_FOUND "Ipopt" coinor-libipopt-dev)

# SuiteSparse, LGPL components only (KLU, AMD, COLAMD, BTF). Debian builds libcholmod with its
# GPL modules (Supernodal, MatrixOps): add it only with the licence note in the README.
find_path(SUITESPARSE_INCLUDE_DIR klu.h PATH_SUFFIXES suitesparse)
foreach(component klu amd colamd btf suitesparseconfig)
  find_library(SUITESPARSE_${component}_LIBRARY ${component})
  if(NOT SUITESPARSE_${component}_LIBRARY)
    set(SUITESPARSE_INCLUDE_DIR SUITESPARSE_INCLUDE_DIR-NOTFOUND)
  endif()
  list(APPEND SUITESPARSE_LIBRARIES ${SUITESPARSE_${component}_LIBRARY})
endforeach()
kestrel_require(SUITESPARSE_INCLUDE_DIR "SuiteSparse (KLU, AMD, COLAMD, BTF)" libsuitesparse-dev)
add_library(kestrel_suitesparse INTERFACE)
target_include_directories(kestrel_suitesparse INTERFACE ${SUITESPARSE_INCLUDE_DIR})
target_link_libraries(kestrel_suitesparse INTERFACE ${SUITESPARSE_LIBRARIES})

# ARPACK (arpack-ng, BSD-3): shift-invert Arnoldi for the large closed-loop certificate.
pkg_check_modules(ARPACK QUIET IMPORTED_TARGET arpack)
kestrel_require(ARPACK_FOUND "ARPACK" libarpack2-dev)

if(KESTREL_BUILD_TESTS)
  find_package(GTest QUIET)
  kestrel_require(GTest_FOUND "GoogleTest" "libgtest-dev libgmock-dev")
endif()
if(KESTREL_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  kestrel_require(benchmark_FOUND "Google Benchmark" libbenchmark-dev)
endif()

# SLICOT is a reference for tests and benchmarks only, never linked into Kestrel's libraries.
set(KESTREL_HAVE_SLICOT OFF)
if(KESTREL_WITH_SLICOT)
  find_library(SLICOT_LIBRARY slicot)
  if(SLICOT_LIBRARY)
    set(KESTREL_HAVE_SLICOT ON)
    add_library(kestrel_slicot_reference INTERFACE)
    target_link_libraries(kestrel_slicot_reference INTERFACE ${SLICOT_LIBRARY} LAPACK::LAPACK gfortran)
    target_compile_definitions(kestrel_slicot_reference INTERFACE KESTREL_HAVE_SLICOT=1)
    target_include_directories(kestrel_slicot_reference INTERFACE ${PROJECT_SOURCE_DIR}/reference/include)
    message(STATUS "SLICOT reference found: ${SLICOT_LIBRARY}")
  else()
    message(STATUS "SLICOT reference not found (libslicot-dev): comparison tests and benchmarks skip")
  endif()
endif()
