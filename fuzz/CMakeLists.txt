# One harness per input format. With RELUME_FUZZ (clang), each is a libFuzzer binary
# relume_fuzz_<name>; in every build, relume_fuzz_<name>_replay runs it over its seed corpus and
# over every input a fuzzer once failed on (fuzz/regressions/<name>/), as an ordinary test.
set(RELUME_FUZZ_HARNESSES calibration dataset image launch mesh models ros_image sim_scene
    virtual_scene)
if(RELUME_BUILD_TESTS)
  add_library(relume_fuzz_replay_main OBJECT replay_main.cpp)
endif()
foreach(name ${RELUME_FUZZ_HARNESSES})
  set(libs relume_lib)
  if(RELUME_FUZZ)
    add_executable(relume_fuzz_${name} ${name}_fuzz.cpp)
    target_link_libraries(relume_fuzz_${name} PRIVATE ${libs})
    target_link_options(relume_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
  if(RELUME_BUILD_TESTS)
    add_executable(relume_fuzz_${name}_replay ${name}_fuzz.cpp $<TARGET_OBJECTS:relume_fuzz_replay_main>)
    target_link_libraries(relume_fuzz_${name}_replay PRIVATE ${libs})
    add_test(NAME Fuzz.${name}.SeedsAndRegressions
             COMMAND relume_fuzz_${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(Fuzz.${name}.SeedsAndRegressions PROPERTIES
                         ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}")
  endif()
endforeach()
