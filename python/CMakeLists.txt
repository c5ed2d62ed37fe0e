# The Python module `kestrel` (pybind11, NumPy arrays in and out; docs/python.md). Built when
# pybind11 and the Python development files are found, skipped with a status line otherwise.
#
# The interpreter is the system one, /usr/bin/python3 (Debian's python3-numpy, python3-pytest
# and python3-dev belong to it), unless Python3_EXECUTABLE is given: a `python3` earlier on PATH
# (pyenv, a venv) may lack NumPy or be another version than the headers.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the kestrel module")
endif()
find_package(Python3 3.9 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  set(PYBIND11_FINDPYTHON ON)  # pybind11 uses the Python3 found above
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND)
  message(STATUS "Kestrel: Python module not built: no Python >= 3.9 with development files at "
                 "${Python3_EXECUTABLE} (Debian python3-dev)")
  return()
elseif(NOT pybind11_FOUND)
  message(STATUS "Kestrel: Python module not built: pybind11 not found (Debian pybind11-dev)")
  return()
endif()
message(STATUS "Kestrel: Python module for ${Python3_EXECUTABLE} (${Python3_VERSION}), "
               "pybind11 ${pybind11_VERSION}")

# The module links the static floors into a shared object, so they are position independent.
set_target_properties(kestrel_base kestrel_solvers kestrel_lti kestrel_weights PROPERTIES
                      POSITION_INDEPENDENT_CODE ON)

pybind11_add_module(kestrel_python MODULE
  src/module.cpp src/models.cpp src/riccati.cpp src/hinf.cpp src/weights.cpp src/codegen.cpp)
set_target_properties(kestrel_python PROPERTIES
  OUTPUT_NAME kestrel
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/module)  # PYTHONPATH of the tests
target_compile_definitions(kestrel_python PRIVATE KESTREL_VERSION="${PROJECT_VERSION}")
target_link_libraries(kestrel_python PRIVATE kestrel_weights kestrel_lti kestrel_solvers
                                             kestrel_options)

# Installed as a top-level module of Debian's site directory under the prefix (the system
# interpreter finds it there for --prefix /usr or /usr/local; otherwise add the folder to
# PYTHONPATH). `cmake --install ... --component python` installs it alone.
set(KESTREL_INSTALL_PYTHONDIR lib/python3/dist-packages CACHE STRING
    "where cmake --install puts the kestrel Python module, relative to the prefix")
install(TARGETS kestrel_python LIBRARY DESTINATION ${KESTREL_INSTALL_PYTHONDIR} COMPONENT python)

if(KESTREL_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, pytest"
                  RESULT_VARIABLE kestrel_python_test_modules OUTPUT_QUIET ERROR_QUIET)
  if(NOT kestrel_python_test_modules EQUAL 0)
    message(STATUS "Kestrel: Python tests not registered (${Python3_EXECUTABLE} lacks numpy or "
                   "pytest: Debian python3-numpy, python3-pytest)")
    return()
  endif()
  # -p no:cacheprovider and no bytecode: nothing written into the source tree.
  add_test(NAME python_module
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_module PROPERTIES
    ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:kestrel_python>;PYTHONDONTWRITEBYTECODE=1"
    LABELS python)
  # The installed module imports from the prefix alone (no build tree on PYTHONPATH).
  add_test(NAME python_module.installed
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/install-test
                   -DPYTHONDIR=${KESTREL_INSTALL_PYTHONDIR} -DPYTHON=${Python3_EXECUTABLE}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/installed_module.cmake)
  set_tests_properties(python_module.installed PROPERTIES LABELS "python;install")
endif()
