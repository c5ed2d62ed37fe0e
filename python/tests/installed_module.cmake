# ctest python_module.installed: installs the python component of BUILD_DIR into PREFIX and
# imports it from there with only PREFIX/PYTHONDIR on PYTHONPATH: the norm of 1/(s + 1) is 1.
# cmake -DBUILD_DIR= -DPREFIX= -DPYTHONDIR= -DPYTHON= -P installed_module.cmake
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE ${PREFIX})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --component python
                        --prefix ${PREFIX}
                RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install --component python: exit ${rc}\n${err}")
endif()
file(GLOB module ${PREFIX}/${PYTHONDIR}/kestrel*.so)
if(NOT module)
  message(FATAL_ERROR "cmake --install did not put the kestrel module in ${PREFIX}/${PYTHONDIR}")
endif()
set(script "import kestrel; print(kestrel.__file__); print(kestrel.hinfnorm(kestrel.tf2ss([1.0], [1.0, 1.0])).norm)")
execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PREFIX}/${PYTHONDIR}
                        ${PYTHON} -c "${script}"
                WORKING_DIRECTORY ${PREFIX}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "import of the installed module failed: exit ${rc}\n${out}\n${err}")
endif()
string(REPLACE "\n" ";" lines "${out}")
list(GET lines 0 file)
list(GET lines 1 norm)
string(FIND "${file}" "${PREFIX}/" at)
if(NOT at EQUAL 0)
  message(FATAL_ERROR "imported ${file}, not the module under ${PREFIX}")
endif()
if(NOT norm MATCHES "^(1\\.0|0\\.9999999)")
  message(FATAL_ERROR "||1/(s+1)||inf from the installed module: expected 1, got ${norm}")
endif()
message(STATUS "installed module ${file}: ||1/(s+1)||inf = ${norm}")
