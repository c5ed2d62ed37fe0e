# Campaigns of independent runs: serial, threaded, or across MPI ranks (docs/scale-out.md).
# The only place Kestrel uses MPI.
find_package(Threads REQUIRED)
set(MPI_CXX_SKIP_MPICXX TRUE)  # the C API only, no libmpi_cxx
find_package(MPI COMPONENTS CXX QUIET)
include(CMakeDependentOption)
cmake_dependent_option(KESTREL_WITH_MPI "Run campaigns across MPI ranks (Open MPI: libopenmpi-dev)"
                       ON "MPI_CXX_FOUND" OFF)

file(GLOB KESTREL_CAMPAIGN_SOURCES CONFIGURE_DEPENDS src/*.cpp)
if(NOT KESTREL_WITH_MPI)
  list(FILTER KESTREL_CAMPAIGN_SOURCES EXCLUDE REGEX "mpi_runner\\.cpp$")
endif()
add_library(kestrel_campaign STATIC ${KESTREL_CAMPAIGN_SOURCES})
add_library(kestrel::campaign ALIAS kestrel_campaign)
target_include_directories(kestrel_campaign PUBLIC include)
target_link_libraries(kestrel_campaign PUBLIC kestrel_lti PRIVATE kestrel_options Threads::Threads)
if(KESTREL_WITH_MPI)
  target_link_libraries(kestrel_campaign PRIVATE MPI::MPI_CXX)
  target_compile_definitions(kestrel_campaign PRIVATE KESTREL_WITH_MPI=1)
  message(STATUS "Campaigns across MPI ranks: MPI ${MPI_CXX_VERSION}, ${MPIEXEC_EXECUTABLE}")
else()
  message(STATUS "Campaigns without MPI (threaded only): install libopenmpi-dev for mpirun")
endif()
set(KESTREL_WITH_MPI ${KESTREL_WITH_MPI} PARENT_SCOPE)
