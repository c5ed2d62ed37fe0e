# Campaigns of independent runs: serial, threaded, or across MPI ranks (docs/scale-out.md).
# The only place Kestrel uses MPI (KESTREL_WITH_MPI: cmake/KestrelDependencies.cmake).
find_package(Threads REQUIRED)

file(GLOB KESTREL_CAMPAIGN_SOURCES CONFIGURE_DEPENDS src/*.cpp)
if(NOT KESTREL_WITH_MPI)
  list(FILTER KESTREL_CAMPAIGN_SOURCES EXCLUDE REGEX "mpi_runner\\.cpp$")
endif()
add_library(kestrel_campaign STATIC ${KESTREL_CAMPAIGN_SOURCES})
add_library(kestrel::campaign ALIAS kestrel_campaign)
target_include_directories(kestrel_campaign PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kestrel_campaign PUBLIC kestrel_lti PRIVATE kestrel_lapack $<BUILD_INTERFACE:kestrel_options>
                      Threads::Threads)  # kestrel_lapack: openblas_set_num_threads
if(KESTREL_WITH_MPI)
  target_link_libraries(kestrel_campaign PRIVATE MPI::MPI_CXX)
  target_compile_definitions(kestrel_campaign PRIVATE KESTREL_WITH_MPI=1)
  message(STATUS "Campaigns across MPI ranks: MPI ${MPI_CXX_VERSION}, ${MPIEXEC_EXECUTABLE}")
else()
  message(STATUS "Campaigns without MPI (threaded only): install libopenmpi-dev for mpirun")
endif()
