# The dual-stage ISP application (Song, Zhou, Sun & Qi 2018): design, runtime controller,
# truth-plant simulation and Monte-Carlo validation, built from the floors below.
find_package(Threads REQUIRED)
file(GLOB KESTREL_DUALSTAGE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_dualstage STATIC ${KESTREL_DUALSTAGE_SOURCES})
add_library(kestrel::dualstage ALIAS kestrel_dualstage)
target_include_directories(kestrel_dualstage PUBLIC include)
target_link_libraries(kestrel_dualstage
  PUBLIC kestrel_weights kestrel_lti
  PRIVATE kestrel_options Threads::Threads)
