# ctest install.consumer: installs this build into WORK_DIR/prefix, checks what landed there,
# then builds tests/install/consumer against it twice (find_package(Kestrel), and pkg-config
# kestrel), runs both programs and checks their output: the CARE gain of the double integrator.
# cmake -DBUILD_DIR= -DCONSUMER_DIR= -DWORK_DIR= -DLIBDIR= -DCXX= [-DLAUNCHER=] [-DPKG_CONFIG=]
#       -DGENERATOR= -P consumer_test.cmake
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    list(JOIN ARGN " " command)
    message(FATAL_ERROR "${command}: exit ${rc}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

set(prefix ${WORK_DIR}/prefix)
file(REMOVE_RECURSE ${WORK_DIR})
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})

foreach(path bin/kestrel ${LIBDIR}/libkestrel_base.a ${LIBDIR}/libkestrel_solvers.a ${LIBDIR}/libkestrel_lti.a
             ${LIBDIR}/libkestrel_weights.a ${LIBDIR}/libkestrel_dualstage.a
             ${LIBDIR}/libkestrel_campaign.a ${LIBDIR}/libkestrel_design.a
             include/kestrel/design/dualstage_recipe.hpp include/kestrel/base/invalid_input.hpp include/kestrel/solvers/riccati.hpp
             include/kestrel/lti/state_space.hpp include/kestrel/weights/frf_readers.hpp
             include/kestrel/dualstage/plant.hpp ${LIBDIR}/cmake/Kestrel/KestrelConfig.cmake
             ${LIBDIR}/cmake/Kestrel/KestrelConfigVersion.cmake ${LIBDIR}/pkgconfig/kestrel.pc
             share/doc/kestrel/README.md share/doc/kestrel/user-guide.md
             share/kestrel/data/dualstage/default.json)
  if(NOT EXISTS ${prefix}/${path})
    message(FATAL_ERROR "cmake --install did not install ${path}")
  endif()
endforeach()
# Build-only targets (warnings, sanitizers) must not reach a consumer.
file(GLOB targets_files ${prefix}/${LIBDIR}/cmake/Kestrel/KestrelTargets*.cmake)
foreach(file ${targets_files})
  file(READ ${file} text)
  if(text MATCHES "kestrel_options|-Wpedantic|${BUILD_DIR}")
    message(FATAL_ERROR "${file} exports a build-only setting: ${CMAKE_MATCH_0}")
  endif()
endforeach()

# The program checks K and the poles against the closed form itself (1e-12) and says so.
# The installed kestrel reads its own share/kestrel/data (before the source tree's data/):
# CAREX 1.3 reads BB01103.dat; with the installed copy hidden the example is not there.
set(ENV{KESTREL_DATA} "")
set(ENV{KESTREL_RICCATI_DATA} "")
set(bench ${prefix}/bin/kestrel bench riccati --suite carex --examples 1.3 --methods schur)
run(${bench})
if(NOT run_output MATCHES "carex 1\\.3 +4 schur +ok")
  message(FATAL_ERROR "installed kestrel bench riccati printed\n${run_output}")
endif()
file(RENAME ${prefix}/share/kestrel/data/slicot ${prefix}/share/kestrel/data/slicot.hidden)
execute_process(COMMAND ${bench} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(RENAME ${prefix}/share/kestrel/data/slicot.hidden ${prefix}/share/kestrel/data/slicot)
if(rc EQUAL 0 OR NOT err MATCHES "no example 1\\.3")
  message(FATAL_ERROR "installed kestrel did not read share/kestrel/data: exit ${rc}\n${out}${err}")
endif()

set(expected_gain "K = \\[1[.0-9]*, 1\\.732050807568877[0-9]*\\] .*agree with the closed form to 1e-12")

# 1. CMake: find_package(Kestrel) and Kestrel::weights.
set(launcher_args)
if(LAUNCHER)
  set(launcher_args -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
endif()
run(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} ${launcher_args}
    -DCMAKE_PREFIX_PATH=${prefix})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/care_gain)
message(STATUS "find_package consumer: ${run_output}")
if(NOT run_output MATCHES "${expected_gain}")
  message(FATAL_ERROR "care_gain printed\n${run_output}\nexpected a line matching ${expected_gain}")
endif()

# 2. pkg-config: the same program from one compiler command line.
if(PKG_CONFIG)
  set(ENV{PKG_CONFIG_PATH} ${prefix}/${LIBDIR}/pkgconfig)
  run(${PKG_CONFIG} --cflags --libs kestrel)
  separate_arguments(flags UNIX_COMMAND "${run_output}")
  run(${LAUNCHER} ${CXX} -std=c++20 -O1 ${CONSUMER_DIR}/main.cpp -o ${WORK_DIR}/care_gain_pc ${flags})
  run(${WORK_DIR}/care_gain_pc)
  message(STATUS "pkg-config consumer: ${run_output}")
  if(NOT run_output MATCHES "${expected_gain}")
    message(FATAL_ERROR "care_gain_pc printed\n${run_output}\nexpected ${expected_gain}")
  endif()
endif()
