# Floor 0: the vocabulary every floor shares (matrix types, the invalid-input exception and its
# checks, the round-trip number format, the worker pool, the seeded random-number policy).
file(GLOB KESTREL_BASE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_base STATIC ${KESTREL_BASE_SOURCES})
target_include_directories(kestrel_base PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kestrel_base
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE $<BUILD_INTERFACE:kestrel_options>)
