find_package(benchmark REQUIRED)
file(GLOB STATLIN_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${STATLIN_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE statlin_problems statlin_direct statlin_shooting
    statlin_continuation
    benchmark::benchmark statlin_warnings)
  target_compile_definitions(${name} PRIVATE STATLIN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
