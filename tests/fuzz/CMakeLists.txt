# One harness per reader of outside input (docs/reliability.md, "Fuzzing"):
#   config        a TOML config and `--set` overrides (problems/registry.hpp)
#   control_csv   simulate's control CSV and a continuation's path.csv
#   solution      solution.json as solve --init, mc and pmp read it
#   continuation  continuation.json as continue --resume reads it
# With STATLIN_FUZZ each is a libFuzzer program (fuzz_<name>, run by
# scripts/fuzz.sh). Without, the same harness is linked with replay_main.cpp
# (fuzz_replay_<name>) and a test replays every file of corpus/<name>/ and
# crashers/<name>/ through it: an input that once crashed stays fixed.
set(STATLIN_FUZZ_HARNESSES config control_csv solution continuation)
foreach(h ${STATLIN_FUZZ_HARNESSES})
  if(STATLIN_FUZZ)
    set(target fuzz_${h})
    add_executable(${target} fuzz_${h}.cpp)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    set(target fuzz_replay_${h})
    add_executable(${target} fuzz_${h}.cpp replay_main.cpp)
    add_test(NAME FuzzReplay.${h}
      COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h} ${CMAKE_CURRENT_SOURCE_DIR}/crashers/${h})
    set_tests_properties(FuzzReplay.${h} PROPERTIES TIMEOUT 300 LABELS fuzz-replay)
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE statlin_studies ${STATLIN_WARNINGS})
endforeach()
