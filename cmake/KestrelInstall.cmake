# `cmake --install`: the kestrel executable, the static libraries of the floors and of the
# applications, their public headers, the docs, the bundled data, a CMake package
# (find_package(Kestrel): Kestrel::base, Kestrel::solvers, Kestrel::lti, Kestrel::weights, Kestrel::dualstage,
# Kestrel::campaign, Kestrel::design) and a pkg-config file (kestrel.pc). KestrelConfig.cmake
# finds the dependencies again the way cmake/KestrelDependencies.cmake finds them here.
include(CMakePackageConfigHelpers)

set(KESTREL_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/Kestrel)
# Where the installed kestrel looks for its data (relative to its own directory: relocatable).
set(KESTREL_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/kestrel/data)

# The exported names, and the same names inside this build (for add_subdirectory users).
foreach(name base solvers lti weights dualstage campaign design)
  set_target_properties(kestrel_${name} PROPERTIES EXPORT_NAME ${name})
  add_library(Kestrel::${name} ALIAS kestrel_${name})
endforeach()
# LAPACKE + OpenBLAS and the LGPL SuiteSparse libraries the static archives need at link time.
set_target_properties(kestrel_lapack PROPERTIES EXPORT_NAME detail_lapack)
set_target_properties(kestrel_suitesparse PROPERTIES EXPORT_NAME detail_suitesparse)

install(TARGETS kestrel
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS kestrel_base kestrel_solvers kestrel_lti kestrel_weights kestrel_dualstage kestrel_campaign
                kestrel_design
                kestrel_lapack kestrel_suitesparse
        EXPORT KestrelTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(floor base solvers lib weights apps/dualstage apps/campaign apps/design)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${floor}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
install(EXPORT KestrelTargets NAMESPACE Kestrel:: DESTINATION ${KESTREL_INSTALL_CMAKEDIR})

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/KestrelConfig.cmake.in
  ${PROJECT_BINARY_DIR}/KestrelConfig.cmake INSTALL_DESTINATION ${KESTREL_INSTALL_CMAKEDIR})
# 0.x: a minor release may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/KestrelConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/KestrelConfig.cmake ${PROJECT_BINARY_DIR}/KestrelConfigVersion.cmake
        DESTINATION ${KESTREL_INSTALL_CMAKEDIR})

# The prefix relative to the .pc file's folder, so that the installed tree can move.
file(RELATIVE_PATH KESTREL_PC_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
configure_file(${CMAKE_CURRENT_LIST_DIR}/kestrel.pc.in ${PROJECT_BINARY_DIR}/kestrel.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/kestrel.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# share/doc/kestrel (CMAKE_INSTALL_DOCDIR would be share/doc/Kestrel, after the project name)
set(KESTREL_INSTALL_DOCDIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/kestrel)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${KESTREL_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/LICENSE
        DESTINATION ${KESTREL_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/ DESTINATION ${KESTREL_INSTALL_DATADIR}
        PATTERN "synthetic" EXCLUDE)  # the FRF generator's source, built from the tree
