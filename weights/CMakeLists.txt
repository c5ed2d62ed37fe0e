# Floor 3: FRF data, uncertainty radii and weight fitting (NLopt, Ipopt).
file(GLOB KESTREL_WEIGHTS_SOURCES CONFIGURE_DEPENDS src/*.cpp)
if(KESTREL_WEIGHTS_SOURCES)
  add_library(kestrel_weights STATIC ${KESTREL_WEIGHTS_SOURCES})
  add_library(kestrel::weights ALIAS kestrel_weights)
  target_include_directories(kestrel_weights PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(kestrel_weights
    PUBLIC kestrel_lti
    PRIVATE $<BUILD_INTERFACE:kestrel_options> PkgConfig::NLOPT PkgConfig::IPOPT PkgConfig::MATIO)
endif()

# Generator of the bundled synthetic FRFs in data/frf/ (run by hand, not by the tests).
if(TARGET kestrel_weights)
  add_executable(kestrel_generate_frf ${PROJECT_SOURCE_DIR}/data/synthetic/generate_frf.cpp)
  target_link_libraries(kestrel_generate_frf PRIVATE kestrel_weights kestrel_options)
endif()
