# The design recipes behind `kestrel design`: their stages as a library that C++ callers (and
# the CLI, which only parses, calls and prints) reach alike.
file(GLOB KESTREL_DESIGN_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_design STATIC ${KESTREL_DESIGN_SOURCES})
add_library(kestrel::design ALIAS kestrel_design)
target_include_directories(kestrel_design PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kestrel_design PUBLIC kestrel_dualstage kestrel_weights kestrel_lti
                      PRIVATE $<BUILD_INTERFACE:kestrel_options>)
