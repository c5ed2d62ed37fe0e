cmake_minimum_required(VERSION 3.25)
project(Kestrel VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Robust-control design toolbox")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(KESTREL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(KESTREL_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(KESTREL_WITH_SLICOT "Link Debian's libslicot into tests and benchmarks as a reference (GPL-2+)" ON)
option(KESTREL_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(KESTREL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(KESTREL_BUILD_PYTHON "Build the Python module when pybind11 and python3-dev are found" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(KestrelWarnings)
include(KestrelDependencies)

# The shared vocabulary, then the four floors; each uses only those listed before it.
add_subdirectory(base)
add_subdirectory(solvers)
add_subdirectory(lib)
add_subdirectory(weights)
add_subdirectory(apps)
include(KestrelInstall)  # cmake --install, find_package(Kestrel), kestrel.pc

if(KESTREL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The Python module (python/; after enable_testing, which its pytest run needs).
if(KESTREL_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(KESTREL_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
# The fuzz targets: libFuzzer programs (KESTREL_BUILD_FUZZERS) and, with the tests, their
# corpus replayed by ctest.
if(KESTREL_BUILD_FUZZERS OR KESTREL_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
