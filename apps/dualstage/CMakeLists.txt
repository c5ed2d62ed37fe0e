# The seed's method: the dual-stage ISP design, built on the floors below.
file(GLOB_RECURSE KESTREL_DUALSTAGE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_dualstage STATIC ${KESTREL_DUALSTAGE_SOURCES})
add_library(kestrel::dualstage ALIAS kestrel_dualstage)
target_include_directories(kestrel_dualstage PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(Threads REQUIRED)  # the Monte-Carlo pool
target_link_libraries(kestrel_dualstage PUBLIC kestrel_weights kestrel_lti
                      PRIVATE $<BUILD_INTERFACE:kestrel_options> Threads::Threads)
