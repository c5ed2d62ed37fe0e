# Floor 2: the LTI toolbox (models, algebra, frequency response, norms, simulation, I/O).
file(GLOB_RECURSE KESTREL_LTI_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_lti STATIC ${KESTREL_LTI_SOURCES})
add_library(kestrel::lti ALIAS kestrel_lti)
target_include_directories(kestrel_lti PUBLIC include)
target_link_libraries(kestrel_lti
  PUBLIC kestrel_solvers nlohmann_json::nlohmann_json
  PRIVATE kestrel_options kestrel_lapack PkgConfig::MATIO ZLIB::ZLIB Threads::Threads yaml-cpp
          tomlplusplus::tomlplusplus)
