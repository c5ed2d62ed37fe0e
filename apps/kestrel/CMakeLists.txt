# The one command-line executable.
file(GLOB KESTREL_CLI_SOURCES CONFIGURE_DEPENDS *.cpp)
add_executable(kestrel ${KESTREL_CLI_SOURCES})
target_link_libraries(kestrel PRIVATE kestrel_design kestrel_dualstage kestrel_weights kestrel_lti kestrel_riccati_benchmarks
                      kestrel_campaign CLI11::CLI11 kestrel_options)
