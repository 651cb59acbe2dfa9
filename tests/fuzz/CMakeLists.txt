# Loader fuzz harnesses (docs/reliability.md, "Fuzzing"). Each fuzz_<name>.cpp defines
# LLVMFuzzerTestOneInput and links against fuzz_driver.cpp, a seeded deterministic mutation
# loop, so it builds with g++; OTDF_LIBFUZZER=ON (with clang++) adds libfuzzer_<name> too.
# Per harness, ctest gets:
#   fuzz_<name>              a bounded run: fixed seed and iteration count, from seeds/<name>
#                            (and regressions/<name>); a crash writes the input under
#                            <build>/fuzz-artifacts/<name>/
#   fuzz_<name>_regressions  every input of regressions/<name> and seeds/<name> once
# Both carry the ctest label "fuzz". fuzz_time_cap_fails checks that a run cut short by its
# time cap fails rather than passing with fewer iterations than asked.
option(OTDF_LIBFUZZER "Also build libfuzzer_<harness> executables (needs clang++)" OFF)

set(_fuzz_dir ${CMAKE_CURRENT_SOURCE_DIR})
add_library(otdf_fuzz_driver OBJECT fuzz_driver.cpp)
target_link_libraries(otdf_fuzz_driver PRIVATE otdf_build_flags)

# otdf_add_fuzz(<name> <iterations> [ctest|manual] <libraries>...)
function(otdf_add_fuzz name iterations mode)
  add_executable(fuzz_${name} fuzz_${name}.cpp $<TARGET_OBJECTS:otdf_fuzz_driver>)
  target_link_libraries(fuzz_${name} PRIVATE otdf otdf_build_flags ${ARGN})
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  if(OTDF_LIBFUZZER)
    add_executable(libfuzzer_${name} fuzz_${name}.cpp)
    target_link_libraries(libfuzzer_${name} PRIVATE otdf otdf_build_flags ${ARGN})
    target_compile_options(libfuzzer_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(libfuzzer_${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(libfuzzer_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endif()
  if(NOT mode STREQUAL "ctest")
    return()
  endif()
  set(_dict)
  if(EXISTS ${_fuzz_dir}/${name}.dict)
    set(_dict --dict ${_fuzz_dir}/${name}.dict)
  endif()
  set(_seeds ${_fuzz_dir}/seeds/${name})
  set(_regr ${_fuzz_dir}/regressions/${name})
  add_test(NAME fuzz_${name}
    COMMAND fuzz_${name} --seed 1 --iterations ${iterations} --seconds 300 ${_dict}
            --artifact ${CMAKE_BINARY_DIR}/fuzz-artifacts/${name} ${_seeds} ${_regr})
  add_test(NAME fuzz_${name}_regressions COMMAND fuzz_${name} --replay ${_regr} ${_seeds})
  set_tests_properties(fuzz_${name} fuzz_${name}_regressions PROPERTIES LABELS fuzz TIMEOUT 900
    ENVIRONMENT "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
endfunction()

otdf_add_fuzz(checkpoint 20000 ctest)
if(TARGET otdf_io)
  otdf_add_fuzz(config 20000 ctest otdf_io)
endif()
if(TARGET otdf_hdf5)
  otdf_add_fuzz(d4rl 1500 ctest otdf_hdf5)
  otdf_add_fuzz(score_file 800 ctest otdf_hdf5)
  otdf_add_fuzz(npz 2000 ctest otdf_hdf5)
  add_test(NAME fuzz_time_cap_fails
    COMMAND sh -c "out=$(\"$0\" --seed 1 --iterations 1000000000 --seconds 0.2 \"$1\" 2>&1); rc=$?; echo \"$out\" | tail -1; [ $rc -eq 1 ] && echo \"$out\" | grep -q 'time cap of 0.2 s reached after [0-9]* of 1000000000 iterations: the run is not the fixed one'"
            $<TARGET_FILE:fuzz_npz> ${_fuzz_dir}/seeds/npz)
  set_tests_properties(fuzz_time_cap_fails PROPERTIES LABELS fuzz TIMEOUT 60
    ENVIRONMENT "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
  otdf_add_fuzz(hdf5_raw 0 manual otdf_hdf5)
endif()
