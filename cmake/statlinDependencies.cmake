# The libraries statlin's targets link, found the same way when statlin is
# built and when an installed statlin is found by find_package(statlin):
# Eigen, Boost (Odeint, headers), nlohmann-json, NLopt, threads, IPOPT (through
# pkg-config: PkgConfig::STATLIN_IPOPT) and SUNDIALS (statlin::SUNDIALS: the
# CVODES, KINSOL and serial vector/dense solver libraries and their headers).
# All are Debian 12 packages (scripts/install-deps.sh).
# REQUIRED in both: a consumer without one of them cannot link statlin.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(NLopt REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STATLIN_IPOPT REQUIRED IMPORTED_TARGET ipopt)

if(NOT TARGET statlin::SUNDIALS)
  find_path(STATLIN_SUNDIALS_INCLUDE cvodes/cvodes.h REQUIRED)
  set(_statlin_sundials_libraries "")
  foreach(lib cvodes kinsol nvecserial sunmatrixdense sunlinsoldense generic)
    find_library(STATLIN_SUNDIALS_${lib}_LIBRARY sundials_${lib} REQUIRED)
    list(APPEND _statlin_sundials_libraries ${STATLIN_SUNDIALS_${lib}_LIBRARY})
  endforeach()
  add_library(statlin::SUNDIALS INTERFACE IMPORTED)
  set_target_properties(statlin::SUNDIALS PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${STATLIN_SUNDIALS_INCLUDE}"
    INTERFACE_LINK_LIBRARIES "${_statlin_sundials_libraries}")
  unset(_statlin_sundials_libraries)
endif()
