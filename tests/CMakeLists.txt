find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per kind of test, each labelled for ctest (`ctest -L unit`):
#   unit/        in-process and fast (`ctest -L unit` runs in under a minute);
#   cli/         tests that run the statlin binary (support/cli_run.hpp);
#   regression/  long tests: the paper's problems solved, continued and
#                sampled in full, and reference data in data/.
# `ctest` without a label (`make test`) runs every kind.
foreach(kind unit cli regression)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${kind}/test_*.cpp)
  add_executable(statlin_${kind}_tests ${sources})
  target_include_directories(statlin_${kind}_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(statlin_${kind}_tests PRIVATE statlin_studies GTest::gtest_main
    ${STATLIN_WARNINGS})
  target_compile_definitions(statlin_${kind}_tests PRIVATE STATLIN_BINARY="$<TARGET_FILE:statlin>"
    STATLIN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(statlin_${kind}_tests statlin)
  gtest_discover_tests(statlin_${kind}_tests DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 600 LABELS ${kind})
endforeach()

# The reduced paper run (coarse grids, short Monte Carlo and paths) against
# data/paper_reduced_reference.csv with the tolerances stated in the script.
add_test(NAME PaperReducedMatchesTheReference
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/paper/check_reduced.py --bin $<TARGET_FILE:statlin>)
# COST: ctest -j starts the longest test first instead of last.
# make_paper.py drives statlin through the Python module of this build.
set_tests_properties(PaperReducedMatchesTheReference PROPERTIES TIMEOUT 900 COST 1000
  LABELS regression ENVIRONMENT "STATLIN_PYTHONPATH=${CMAKE_BINARY_DIR}/python")

# Faults from outside the program: signals, kill and resume, failed writes,
# --max-wall, a NaN right-hand side (tests/cli/check_faults.py; docs/reliability.md).
foreach(case signals resume write-error max-wall nan)
  add_test(NAME Faults.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_faults.py
    --bin $<TARGET_FILE:statlin> --work ${CMAKE_BINARY_DIR}/tests/faults-work ${case})
  set_tests_properties(Faults.${case} PROPERTIES TIMEOUT 300 LABELS cli)
endforeach()

# The include direction of docs/architecture.md (and the check's own test).
add_test(NAME Architecture.IncludesFollowTheLayers
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_layers_test.py
  ${CMAKE_SOURCE_DIR})
set_tests_properties(Architecture.IncludesFollowTheLayers PROPERTIES LABELS unit)

# The installed package as a user gets it: `cmake --install` into a fresh
# prefix under the build tree, then examples/dubins_obstacles configured
# against that prefix alone, built and run (tests/install/check_install.py).
add_test(NAME Install.OutOfTreeExample
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.py
  --cmake ${CMAKE_COMMAND} --source-dir ${CMAKE_SOURCE_DIR} --build-dir ${CMAKE_BINARY_DIR}
  --cxx=${CMAKE_CXX_COMPILER} "--launcher=${CMAKE_CXX_COMPILER_LAUNCHER}"
  "--generator=${CMAKE_GENERATOR}")
set_tests_properties(Install.OutOfTreeExample PROPERTIES TIMEOUT 900 COST 500 LABELS install)

# The Monte Carlo on 2 (and 3) MPI processes against one, byte for byte, and
# the exit status every process agrees on (tests/mpi/check_mpi.py; label mpi).
# MPI.Solve writes the solutions the other cases sample.
if(STATLIN_MPI AND MPIEXEC_EXECUTABLE)
  set(STATLIN_MPI_WORK ${CMAKE_BINARY_DIR}/tests/mpi-work)
  foreach(case solve mc-open-loop mc-feedback simulate bad-input write-error other-commands)
    string(REPLACE "-" ";" words ${case})
    set(name "")
    foreach(word ${words})
      string(SUBSTRING ${word} 0 1 first)
      string(TOUPPER ${first} first)
      string(SUBSTRING ${word} 1 -1 rest)
      string(APPEND name ${first}${rest})
    endforeach()
    add_test(NAME MPI.${name}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/check_mpi.py
      --bin $<TARGET_FILE:statlin> --mpiexec ${MPIEXEC_EXECUTABLE} --work ${STATLIN_MPI_WORK} ${case})
    set_tests_properties(MPI.${name} PROPERTIES TIMEOUT 300 LABELS mpi RESOURCE_LOCK mpi_work)
    if(case STREQUAL "solve")
      set_tests_properties(MPI.${name} PROPERTIES FIXTURES_SETUP mpi_solutions)
    else()
      set_tests_properties(MPI.${name} PROPERTIES FIXTURES_REQUIRED mpi_solutions)
    endif()
  endforeach()
endif()

# `statlin sweep` on the double integrator against four separate solves, a
# failing point, a killed sweep resumed, bad input; with MPI also 2 ranks
# against 1, bad input on 2 ranks and a rank killed mid-sweep
# (tests/sweep/check_sweep.py; labels cli and mpi).
set(STATLIN_SWEEP_WORK ${CMAKE_BINARY_DIR}/tests/sweep-work)
set(sweep_cases same-as-solve along failing-point resume bad-input)
if(STATLIN_MPI AND MPIEXEC_EXECUTABLE)
  list(APPEND sweep_cases mpi-same mpi-bad-input mpi-rank-dies)
endif()
foreach(case ${sweep_cases})
  add_test(NAME Sweep.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/sweep/check_sweep.py
    --bin $<TARGET_FILE:statlin> --mpiexec "${MPIEXEC_EXECUTABLE}" --work ${STATLIN_SWEEP_WORK} ${case})
  if(case MATCHES "^mpi")
    set_tests_properties(Sweep.${case} PROPERTIES TIMEOUT 300 LABELS mpi)
  else()
    set_tests_properties(Sweep.${case} PROPERTIES TIMEOUT 300 LABELS cli)
  endif()
endforeach()

# Plans that fly: the files of Problems 7 and 8 with their defaults flown by an
# SL integration written apart from statlin (scipy), against the target and
# what solution.json reports; Problem 5's gap reported; `mc`, `solve --init`
# and `continue --init` read files with and without the `law` block alike
# (tests/flight/fly_from_files.py; labels cli and flight).
set(STATLIN_FLIGHT_WORK ${CMAKE_BINARY_DIR}/tests/flight-work)
foreach(case p8 p7 p5 old-files)
  add_test(NAME Flight.${case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/flight/fly_from_files.py
    --bin $<TARGET_FILE:statlin> --work ${STATLIN_FLIGHT_WORK} ${case})
  set_tests_properties(Flight.${case} PROPERTIES TIMEOUT 300 LABELS "cli;flight")
endforeach()

# The libFuzzer harnesses of the readers of outside input (tests/fuzz/): with
# STATLIN_FUZZ (clang, scripts/fuzz.sh) the fuzzers; otherwise their replay on
# every corpus and crasher file (label fuzz-replay).
add_subdirectory(fuzz)
