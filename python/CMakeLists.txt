# The Python module `statlin`: the C++ extension statlin._statlin (a thin
# binding of the studies/ entry points) and the pure-Python package around it.
# In the build tree the package is build/python/statlin (PYTHONPATH=build/python);
# `cmake --install` puts it in <prefix>/lib/python3.X/dist-packages/statlin, on
# Debian's path for the prefixes /usr/local and /usr.
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python of the module (and its tests)")
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG REQUIRED)
set(STATLIN_PYTHON_INSTALL_DIR
  lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
  CACHE STRING "Where `cmake --install` puts the statlin package, relative to the prefix")

set(STATLIN_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/statlin)
# NO_EXTRAS: no LTO and no strip (a faster link; the numbers are the libraries').
pybind11_add_module(statlin_python MODULE NO_EXTRAS statlin_module.cpp)
set_target_properties(statlin_python PROPERTIES OUTPUT_NAME _statlin CXX_VISIBILITY_PRESET hidden
  LIBRARY_OUTPUT_DIRECTORY ${STATLIN_PYTHON_PACKAGE_DIR})
target_link_libraries(statlin_python PRIVATE statlin_studies ${STATLIN_WARNINGS})

# The pure-Python files, copied (configure_file re-runs when one changes).
file(GLOB STATLIN_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/statlin/*.py)
foreach(file ${STATLIN_PYTHON_SOURCES})
  get_filename_component(name ${file} NAME)
  configure_file(${file} ${STATLIN_PYTHON_PACKAGE_DIR}/${name} COPYONLY)
endforeach()

install(TARGETS statlin_python LIBRARY DESTINATION ${STATLIN_PYTHON_INSTALL_DIR}/statlin)
install(FILES ${STATLIN_PYTHON_SOURCES} DESTINATION ${STATLIN_PYTHON_INSTALL_DIR}/statlin)

# tests/python/test_*.py, one ctest each (ctest -j2 runs two at once), label `python`.
if(STATLIN_BUILD_TESTS)
  file(GLOB STATLIN_PYTHON_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/python/test_*.py)
  foreach(test ${STATLIN_PYTHON_TESTS})
    get_filename_component(name ${test} NAME_WE)
    add_test(NAME Python.${name}
      COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test})
    set_tests_properties(Python.${name} PROPERTIES LABELS python TIMEOUT 300
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;STATLIN_BINARY=$<TARGET_FILE:statlin>;STATLIN_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  endforeach()
  # The scripts of examples/python/, as a researcher runs them: each checks its
  # own result (a Monte Carlo interval, the collocation error shrinking) and
  # exits 1 when it fails.
  file(GLOB STATLIN_PYTHON_EXAMPLES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/examples/python/*.py)
  foreach(script ${STATLIN_PYTHON_EXAMPLES})
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME Python.examples.${name}
      COMMAND ${Python_EXECUTABLE} ${script} --out ${CMAKE_BINARY_DIR}/examples-python/${name})
    set_tests_properties(Python.examples.${name} PROPERTIES LABELS python TIMEOUT 300
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MPLBACKEND=Agg")
  endforeach()
endif()
