find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB STATLIN_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(statlin_tests ${STATLIN_TEST_SOURCES})
target_link_libraries(statlin_tests PRIVATE statlin_studies GTest::gtest_main statlin_warnings)
target_compile_definitions(statlin_tests PRIVATE STATLIN_BINARY="$<TARGET_FILE:statlin>"
  STATLIN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(statlin_tests statlin)
gtest_discover_tests(statlin_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The reduced paper run (coarse grids, short Monte Carlo and paths) against
# data/paper_reduced_reference.csv with the tolerances stated in the script.
add_test(NAME PaperReducedMatchesTheReference
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/paper/check_reduced.py --bin $<TARGET_FILE:statlin>)
# COST: ctest -j starts the longest test first instead of last.
set_tests_properties(PaperReducedMatchesTheReference PROPERTIES TIMEOUT 900 COST 1000)

# The include direction of docs/architecture.md (and the check's own test).
add_test(NAME Architecture.IncludesFollowTheLayers
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_layers_test.py
  ${CMAKE_SOURCE_DIR})
