cmake_minimum_required(VERSION 3.20)
project(statlin VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -O3 gives the same bits as -O2 (GCC vectorizes element-wise and never
# reassociates floating point without -ffast-math; checked on collocation,
# multiple shooting, indirect shooting and Monte Carlo outputs) and runs the
# AD-heavy indirect method 1.2x faster (Problem 7, bench/README).
set(CMAKE_CXX_FLAGS_RELEASE "-O3")
# For this machine's CPU only: another 1.6x on the indirect method, but other
# last bits than the default build (Eigen's wider vectors reduce in another
# order, and use FMA), so results committed in the repository come from the
# default build.
option(STATLIN_NATIVE "Tune for this machine's CPU (-march=native)" OFF)
if(STATLIN_NATIVE)
  add_compile_options(-march=native)
endif()
# Sanitizers, for a build of their own (`make sanitize`: build-sanitize/, the
# unit and command-line tests), e.g. -DSTATLIN_SANITIZE=address,undefined. Any
# undefined behaviour stops the program (no recovery), so a test fails on it.
set(STATLIN_SANITIZE "" CACHE STRING "Sanitizers to build with (e.g. address,undefined), or empty")
if(STATLIN_SANITIZE)
  # -O1, as the sanitizers' documentation advises: -O3 with instrumentation took
  # 3.7 times longer to compile (direct/collocation.cpp: 308 s against 84 s),
  # and the arithmetic is the same IEEE operations at either level.
  add_compile_options(-fsanitize=${STATLIN_SANITIZE} -fno-sanitize-recover=all
    -fno-omit-frame-pointer -g -O1)
  add_link_options(-fsanitize=${STATLIN_SANITIZE})
endif()
# libFuzzer harnesses of the readers of outside input (tests/fuzz/,
# scripts/fuzz.sh): clang only. Everything is built with coverage
# instrumentation, AddressSanitizer and UndefinedBehaviorSanitizer, so that a
# finding anywhere under a reader (the problem built from a config, say) stops
# the run; only the harnesses are built (STATLIN_FUZZ_TARGETS).
option(STATLIN_FUZZ "Build the libFuzzer harnesses of tests/fuzz/ (clang)" OFF)
if(STATLIN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "STATLIN_FUZZ needs clang (CXX=clang++-14; scripts/fuzz.sh)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer -g -O1)
  add_link_options(-fsanitize=address,undefined)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries are linked into the Python module (a shared object) too.
# Same bits as without: x86-64 PIC changes addressing, not arithmetic (checked
# with scripts/compare-builds.sh).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(GNUInstallDirs)
set(STATLIN_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/statlin)
set(STATLIN_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/statlin)
set(STATLIN_INSTALL_CONFIGDIR ${CMAKE_INSTALL_DATADIR}/statlin/configs)

option(STATLIN_BUILD_TESTS "Build the unit tests" ON)
option(STATLIN_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(STATLIN_BUILD_PYTHON "Build the Python module (python/)" ON)

# ---- dependencies (all Debian 12 packages; scripts/install-deps.sh) ----------
# The libraries' own (also read by an installed statlin's package config), then
# what only the program and the build need.
include(cmake/statlinDependencies.cmake)
find_package(CLI11 REQUIRED)
find_path(TOMLPP_INCLUDE toml++/toml.h REQUIRED)  # header-only, private to statlin_core
# MPI, for the program only (docs/cluster.md): under mpirun it shares its Monte
# Carlo blocks over the ranks. The libraries and the Python module never link it.
find_package(MPI COMPONENTS CXX QUIET)
option(STATLIN_MPI "The statlin program runs its Monte Carlo on MPI ranks (needs MPI)"
  ${MPI_CXX_FOUND})
if(STATLIN_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "STATLIN_MPI is on but no MPI was found (scripts/install-deps.sh)")
endif()

# Our warnings, for our targets only (never a consumer's: BUILD_INTERFACE).
add_library(statlin_warnings INTERFACE)
target_compile_options(statlin_warnings INTERFACE -Wall -Wextra)
set(STATLIN_WARNINGS $<BUILD_INTERFACE:statlin_warnings>)

# The version, for code (core/version.hpp) as for find_package.
configure_file(src/core/version.hpp.in ${CMAKE_BINARY_DIR}/generated/include/core/version.hpp @ONLY)

# ---- the default configs are embedded in the binary ---------------------------
file(GLOB STATLIN_CONFIGS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/problems/configs/*.toml)
set(STATLIN_CONFIG_CASES "")
foreach(cfg ${STATLIN_CONFIGS})
  get_filename_component(name ${cfg} NAME_WE)
  file(READ ${cfg} text)
  string(APPEND STATLIN_CONFIG_CASES
    "  if (problem_name == \"${name}\") return R\"statlin_toml(${text})statlin_toml\";\n")
endforeach()
configure_file(problems/default_configs.cpp.in ${CMAKE_BINARY_DIR}/generated/default_configs.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${STATLIN_CONFIGS})

# ---- library core (src/): nothing here knows a particular problem -------------
add_library(statlin_core
  src/config/config.cpp
  src/model/config_matrices.cpp
  src/ocp/ocp.cpp
  src/ocp/relaxed_ocp.cpp
  src/integrators/control_law.cpp
  src/integrators/cvodes_integrator.cpp
  src/integrators/cvodes_setup.cpp
  src/integrators/odeint_integrator.cpp
  src/montecarlo/monte_carlo.cpp
  src/io/atomic_file.cpp
  src/io/csv.cpp
  src/io/outputs.cpp
  src/io/solution_file.cpp
  src/io/control_file.cpp
  src/solution/solution.cpp
  src/solvers/newton.cpp
  src/diagnostics/accessibility.cpp
  src/diagnostics/solution_checks.cpp
)
target_include_directories(statlin_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/src>
         $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated/include>
         $<INSTALL_INTERFACE:${STATLIN_INSTALL_INCLUDEDIR}>
  PRIVATE ${TOMLPP_INCLUDE})
target_link_libraries(statlin_core PUBLIC Eigen3::Eigen Boost::boost nlohmann_json::nlohmann_json
  statlin::SUNDIALS Threads::Threads PRIVATE NLopt::nlopt ${STATLIN_WARNINGS})

# ---- problems (problems/): every header and source of the folder ------------------
# A problem is a header that ends with STATLIN_REGISTER_PROBLEM and its TOML in
# problems/configs/; nothing here names one. The generated unit includes every
# header, so that each registration is compiled into the library and kept by
# the linker (problems/registry.cpp calls into it).
file(GLOB STATLIN_PROBLEM_HEADERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/problems/*.hpp)
file(GLOB STATLIN_PROBLEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/problems/*.cpp)
set(STATLIN_PROBLEM_INCLUDES "")
list(LENGTH STATLIN_PROBLEM_HEADERS STATLIN_PROBLEM_HEADER_COUNT)
foreach(header ${STATLIN_PROBLEM_HEADERS})
  get_filename_component(file ${header} NAME)
  string(APPEND STATLIN_PROBLEM_INCLUDES "#include \"problems/${file}\"\n")
endforeach()
configure_file(problems/built_in_problems.cpp.in ${CMAKE_BINARY_DIR}/generated/built_in_problems.cpp
  @ONLY)
add_library(statlin_problems
  ${STATLIN_PROBLEM_SOURCES}
  ${CMAKE_BINARY_DIR}/generated/built_in_problems.cpp
  ${CMAKE_BINARY_DIR}/generated/default_configs.cpp
)
target_include_directories(statlin_problems PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
target_link_libraries(statlin_problems PUBLIC statlin_core PRIVATE ${STATLIN_WARNINGS})

# ---- direct methods (direct/): collocation and multiple shooting, IPOPT ---------
add_library(statlin_direct
  direct/ipopt_solver.cpp
  direct/collocation.cpp
  direct/multiple_shooting.cpp
  direct/relaxation.cpp
  direct/mesh_refinement.cpp
)
target_include_directories(statlin_direct PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
target_link_libraries(statlin_direct PUBLIC statlin_core PkgConfig::STATLIN_IPOPT
  PRIVATE NLopt::nlopt ${STATLIN_WARNINGS})

# ---- indirect method (shooting/): Hamiltonian flow, shooting function, KINSOL / NLopt
add_library(statlin_shooting
  shooting/hamiltonian.cpp
  shooting/shooting_function.cpp
  shooting/indirect_solver.cpp
  shooting/maximum_condition.cpp
)
target_include_directories(statlin_shooting PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
target_link_libraries(statlin_shooting PUBLIC statlin_core PRIVATE ${STATLIN_WARNINGS})

# ---- continuation driver (continuation/): paths in one config parameter ----------
add_library(statlin_continuation continuation/continuation.cpp)
target_include_directories(statlin_continuation PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
target_link_libraries(statlin_continuation PUBLIC statlin_shooting statlin_direct
  PRIVATE ${STATLIN_WARNINGS})

# ---- library entry points (studies/): solve, simulate, monte_carlo, continue_path, compare,
# run_sweep
add_library(statlin_studies
  studies/solve.cpp
  studies/strategy.cpp
  studies/compare.cpp
  studies/solution_files.cpp
  studies/solve_arguments.cpp
  studies/simulate.cpp
  studies/continue_path.cpp
  studies/sweep.cpp
)
target_include_directories(statlin_studies PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
target_link_libraries(statlin_studies PUBLIC statlin_problems statlin_direct statlin_shooting
  statlin_continuation PRIVATE ${STATLIN_WARNINGS})

# ---- command line (cli/) ------------------------------------------------------------
add_executable(statlin cli/main.cpp cli/commands.cpp cli/interrupt.cpp cli/accessibility_command.cpp
  cli/continue_command.cpp cli/compare_command.cpp cli/pmp_command.cpp cli/sweep_command.cpp)
if(STATLIN_MPI)
  # MPI first on the link line: Debian's sequential MUMPS (behind IPOPT) exports
  # stubs of MPI_Init, MPI_Comm_rank and MPI_Finalize, and the first library
  # that defines a symbol is the one every call binds to. MUMPS itself calls
  # only its Fortran stubs, which libmpi does not define.
  target_link_libraries(statlin PRIVATE MPI::MPI_CXX)
  target_sources(statlin PRIVATE cli/process_session_mpi.cpp)
else()
  target_sources(statlin PRIVATE cli/process_session_single.cpp)
endif()
target_link_libraries(statlin PRIVATE statlin_studies CLI11::CLI11 ${STATLIN_WARNINGS})

# ---- statlin::statlin: every library, for a program or module built on statlin ------
add_library(statlin_all INTERFACE)
set_target_properties(statlin_all PROPERTIES EXPORT_NAME statlin)
target_link_libraries(statlin_all INTERFACE statlin_studies)
add_library(statlin::statlin ALIAS statlin_all)

# ---- install: headers, libraries, program, configs and the CMake package ------------
# Headers under include/statlin/ keep the tree's folders ("ocp/ocp.hpp",
# "studies/solve.hpp"; the include convention of docs/architecture.md).
install(DIRECTORY src/ DESTINATION ${STATLIN_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
foreach(dir problems direct shooting continuation studies)
  install(DIRECTORY ${dir}/ DESTINATION ${STATLIN_INSTALL_INCLUDEDIR}/${dir}
    FILES_MATCHING PATTERN "*.hpp" PATTERN configs EXCLUDE)
endforeach()
install(FILES ${CMAKE_BINARY_DIR}/generated/include/core/version.hpp
  DESTINATION ${STATLIN_INSTALL_INCLUDEDIR}/core)
install(DIRECTORY problems/configs/ DESTINATION ${STATLIN_INSTALL_CONFIGDIR})
foreach(lib core problems direct shooting continuation studies)
  set_target_properties(statlin_${lib} PROPERTIES EXPORT_NAME ${lib})
endforeach()
set_target_properties(statlin PROPERTIES EXPORT_NAME cli)
install(TARGETS statlin_core statlin_problems statlin_direct statlin_shooting
  statlin_continuation statlin_studies statlin_all statlin
  EXPORT statlinTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT statlinTargets NAMESPACE statlin:: DESTINATION ${STATLIN_INSTALL_CMAKEDIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/statlinConfig.cmake.in
  ${CMAKE_BINARY_DIR}/generated/statlinConfig.cmake
  INSTALL_DESTINATION ${STATLIN_INSTALL_CMAKEDIR}
  PATH_VARS STATLIN_INSTALL_INCLUDEDIR STATLIN_INSTALL_CONFIGDIR)
# 0.x: a minor version may change the API.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/generated/statlinConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/generated/statlinConfig.cmake
  ${CMAKE_BINARY_DIR}/generated/statlinConfigVersion.cmake cmake/statlinDependencies.cmake
  DESTINATION ${STATLIN_INSTALL_CMAKEDIR})

if(STATLIN_FUZZ)
  # The solvers, which no harness runs (the readers build problems, never
  # solve them), without instrumentation and unoptimised: the fuzz build then
  # takes minutes, not most of an hour (direct/collocation.cpp alone).
  foreach(lib statlin_direct statlin_shooting statlin_continuation)
    target_compile_options(${lib} PRIVATE -fno-sanitize=all -fsanitize-coverage=0 -O0 -g0)
  endforeach()
endif()

if(STATLIN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(STATLIN_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(STATLIN_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
