# The seed's method: the dual-stage ISP design, built on the floors below.
file(GLOB_RECURSE KESTREL_DUALSTAGE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_dualstage STATIC ${KESTREL_DUALSTAGE_SOURCES})
add_library(kestrel::dualstage ALIAS kestrel_dualstage)
target_include_directories(kestrel_dualstage PUBLIC include)
target_link_libraries(kestrel_dualstage PUBLIC kestrel_weights kestrel_lti PRIVATE kestrel_options)
