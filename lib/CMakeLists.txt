# Floor 2: the LTI toolbox (models, algebra, frequency response, norms, simulation, I/O).
file(GLOB_RECURSE KESTREL_LTI_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(kestrel_lti STATIC ${KESTREL_LTI_SOURCES})
add_library(kestrel::lti ALIAS kestrel_lti)
target_include_directories(kestrel_lti PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kestrel_lti
  PUBLIC kestrel_solvers nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:kestrel_options> kestrel_lapack PkgConfig::MATIO ZLIB::ZLIB Threads::Threads yaml-cpp
          tomlplusplus::tomlplusplus)
