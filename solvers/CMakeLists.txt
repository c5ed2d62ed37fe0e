# Floor 1: matrix equations on plain Eigen matrices (Lyapunov, Sylvester, Riccati).
file(GLOB KESTREL_SOLVERS_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_solvers STATIC ${KESTREL_SOLVERS_SOURCES})
add_library(kestrel::solvers ALIAS kestrel_solvers)
target_include_directories(kestrel_solvers PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kestrel_solvers
  PUBLIC kestrel_base
  PRIVATE $<BUILD_INTERFACE:kestrel_options> kestrel_lapack kestrel_suitesparse PkgConfig::ARPACK)
add_subdirectory(benchmark)
