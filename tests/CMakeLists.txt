# Every tests/<layer>/test_*.cpp is one CTest entry, <layer>_test_<file>; the files of a layer
# are compiled into one doctest executable, <layer>_tests (OTDF_UNITY_TESTS, below).
# The layer folder decides which component it links: data/cli need HDF5, env needs MuJoCo.
find_package(doctest REQUIRED)

add_library(otdf_doctest_main OBJECT doctest_main.cpp)
target_link_libraries(otdf_doctest_main PUBLIC doctest::doctest otdf otdf_build_flags)

set(OTDF_SOURCE_DIR ${PROJECT_SOURCE_DIR})
get_filename_component(OTDF_SHARED_DEFAULT ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)

# A test executable <exe> from the list <srcs>, linking the libraries in ARGN; test executables
# are put in build/tests and share the doctest main and the source paths.
function(otdf_test_executable exe srcs)
  add_executable(${exe} ${srcs} $<TARGET_OBJECTS:otdf_doctest_main>)
  target_link_libraries(${exe} PRIVATE doctest::doctest otdf otdf_build_flags ${ARGN})
  target_compile_definitions(${exe} PRIVATE
    OTDF_SOURCE_DIR="${OTDF_SOURCE_DIR}" OTDF_SHARED_DEFAULT="${OTDF_SHARED_DEFAULT}"
    OTDF_BINARY_DIR="${CMAKE_BINARY_DIR}")
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set_property(GLOBAL APPEND PROPERTY OTDF_UNIT_TARGETS ${exe})
endfunction()

# One CTest entry <name> running `exe ARGN`. A filter that selects no test case must not pass
# silently: doctest's summary line with 0 test cases fails the entry.
function(otdf_register_unit_test name exe)
  add_test(NAME ${name} COMMAND ${exe} ${ARGN})
  set_property(GLOBAL APPEND PROPERTY OTDF_UNIT_TESTS ${name})
  # ctest -j2 runs two multi-threaded tests on 2 cores: passive OpenMP waiting keeps
  # oversubscribed threads from spinning away each other's time slices.
  set_tests_properties(${name} PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE"
    FAIL_REGULAR_EXPRESSION "test cases: +0 [|]")
endfunction()

# OTDF_UNITY_TESTS (default): the test files of one layer are compiled together as one
# translation unit into one executable, <layer>_tests. The library is header-only, so every
# test file instantiates the same templates (MLP<float>, Sinkhorn, CVAE, the backbones) and
# parses the same headers; compiled together they are compiled once. Each file keeps its own
# CTest entry, <layer>_test_<file>, which runs only that file's test cases
# (doctest --source-file). OFF: one executable per file, as a debugging aid.
option(OTDF_UNITY_TESTS "Compile each layer's unit tests as one translation unit" ON)

# Files that need their own executable: other compile flags or definitions (the second ISA
# build of test_*_isa.cpp below, LEMON's headers for test_exact_lemon.cpp).
set(OTDF_STANDALONE_TESTS ot/test_exact_lemon)

# The kernel path a -march=native build must take on this host, read from the CPU's own flags
# (/proc/cpuinfo), not from the compiler's macros that core/simd.hpp reads: the native
# test_*_isa.cpp builds check their path against it (the -mno-avx512f copies against avx2-fma).
set(OTDF_HOST_KERNEL_ISA "")
if(OTDF_USE_NATIVE AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND EXISTS /proc/cpuinfo)
  file(STRINGS /proc/cpuinfo _otdf_flags REGEX "^flags" LIMIT_COUNT 1)
  if(_otdf_flags MATCHES " avx512f( |$)")
    set(OTDF_HOST_KERNEL_ISA avx512)
  elseif(_otdf_flags MATCHES " avx2( |$)" AND _otdf_flags MATCHES " fma( |$)")
    set(OTDF_HOST_KERNEL_ISA avx2-fma)
  endif()
endif()

function(otdf_add_test_dir dir)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_*.cpp)
  set(_bundled)
  foreach(src IN LISTS _srcs)
    get_filename_component(name ${src} NAME_WE)
    if(OTDF_UNITY_TESTS AND NOT "${dir}/${name}" IN_LIST OTDF_STANDALONE_TESTS)
      list(APPEND _bundled ${src})
      otdf_register_unit_test(${dir}_${name} ${dir}_tests --source-file=*/tests/${dir}/${name}.cpp)
    else()
      otdf_test_executable(${dir}_${name} ${src} ${ARGN})
      otdf_register_unit_test(${dir}_${name} ${dir}_${name})
      if(name MATCHES "_isa$" AND OTDF_HOST_KERNEL_ISA)
        target_compile_definitions(${dir}_${name} PRIVATE OTDF_EXPECT_KERNEL_ISA="${OTDF_HOST_KERNEL_ISA}")
      endif()
    endif()
    # test_*_isa.cpp check the ISA path of the hand-written kernels (core/simd.hpp): built a
    # second time without AVX-512, so an AVX-512 host checks its avx2-fma path as well.
    if(name MATCHES "_isa$" AND OTDF_USE_NATIVE)
      otdf_test_executable(${dir}_${name}_avx2 ${src} ${ARGN})
      target_compile_options(${dir}_${name}_avx2 PRIVATE -mno-avx512f)
      target_compile_definitions(${dir}_${name}_avx2 PRIVATE OTDF_EXPECT_KERNEL_ISA="avx2-fma")
      otdf_register_unit_test(${dir}_${name}_avx2 ${dir}_${name}_avx2)
    endif()
  endforeach()
  if(_bundled)
    otdf_test_executable(${dir}_tests "${_bundled}" ${ARGN})
    set_target_properties(${dir}_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
    if(OTDF_HOST_KERNEL_ISA)  # read by the test_*_isa.cpp files only
      target_compile_definitions(${dir}_tests PRIVATE OTDF_EXPECT_KERNEL_ISA="${OTDF_HOST_KERNEL_ISA}")
    endif()
  endif()
endfunction()

otdf_add_test_dir(core)
# The guard of otdf_register_unit_test: a filter that selects no test file must fail its entry
# (WILL_FAIL inverts it, so this entry passes only while the guard works).
if(OTDF_UNITY_TESTS)
  otdf_register_unit_test(unit_filter_selecting_nothing_fails core_tests --source-file=*/tests/core/no_such_file.cpp)
  set_tests_properties(unit_filter_selecting_nothing_fails PROPERTIES WILL_FAIL TRUE)
endif()
otdf_add_test_dir(ot)
otdf_add_test_dir(nn)
otdf_add_test_dir(behavior)
otdf_add_test_dir(rl)
if(TARGET otdf_hdf5)
  otdf_add_test_dir(data otdf_hdf5)
endif()
# algo/test_config.cpp and test_demo_report.cpp read run configurations (include/otdf/io).
if(TARGET otdf_hdf5 AND TARGET otdf_io)
  otdf_add_test_dir(algo otdf_hdf5 otdf_io)
endif()
if(TARGET otdf_mujoco AND TARGET otdf_hdf5)
  otdf_add_test_dir(env otdf_mujoco otdf_hdf5)
endif()

# Scoring over MPI (otdf::mpi): a program that tests/cli/test_mpi.sh runs under mpirun with
# several rank counts (a unit test cannot: it needs the launcher).
if(TARGET otdf_mpi)
  add_executable(mpi_scores mpi/mpi_scores.cpp)
  target_link_libraries(mpi_scores PRIVATE otdf_mpi otdf_build_flags)
  set_target_properties(mpi_scores PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
endif()

# The README's C++ snippet ("Composition in 20 lines"), extracted at configure time (a README
# edit re-runs the extraction) and compiled as written: the documented code keeps building.
if(TARGET otdf_hdf5)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/README.md)
  file(READ ${PROJECT_SOURCE_DIR}/README.md _readme)
  string(REGEX MATCH "```cpp\n([^`]*)```" _snippet "${_readme}")
  if(NOT CMAKE_MATCH_1)
    message(FATAL_ERROR "README.md has no ```cpp snippet for the readme_snippet test")
  endif()
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp CONTENT "${CMAKE_MATCH_1}" @ONLY)
  add_executable(readme_snippet ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp)
  target_link_libraries(readme_snippet PRIVATE otdf otdf_hdf5 otdf_build_flags)
  # Only compiled and linked, never run: no optimisation (-O3 code generation of the agent it
  # composes took 47-50 s of compile CPU under load).
  target_compile_options(readme_snippet PRIVATE -O0)
  set_target_properties(readme_snippet PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # The check is the build itself (a snippet that does not compile fails it); this entry only
  # lists it among the tests, and fails if the target was left out of the build.
  add_test(NAME readme_snippet_compiles COMMAND test -x $<TARGET_FILE:readme_snippet>)
endif()

# Loader fuzz harnesses (OTDF_BUILD_FUZZ, on in the sanitizer build): a bounded, seeded
# mutation run per loader (ctest label "fuzz") and the replay of every kept regression input.
if(OTDF_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# The sanitizer suite (scripts/sanitize.sh, docs/reliability.md): every unit test but five
# that repeat another's code on other data or need the otdf program, plus the loader fuzz
# harnesses. One target, so that the build runs in parallel. BUILD/sanitizer_targets.txt lists
# the executables it builds (for the script's coverage check), BUILD/sanitizer_tests.txt the
# CTest entries it runs.
if(OTDF_SANITIZE)
  set(_skip env_test_replay_data_ant env_test_replay_data_hopper env_test_replay_data_walker2d
            ot_test_sinkhorn_pot env_test_cli_replay)
  get_property(_units GLOBAL PROPERTY OTDF_UNIT_TESTS)
  get_property(_targets GLOBAL PROPERTY OTDF_UNIT_TARGETS)
  set(_tests)
  foreach(t IN LISTS _units)
    if(NOT t IN_LIST _skip)
      list(APPEND _tests ${t})
    endif()
  endforeach()
  # A file of its own executable that is skipped need not be built (in a layer's unity
  # executable it is compiled with the others, and only not run).
  list(REMOVE_ITEM _targets ${_skip})
  foreach(h checkpoint config d4rl score_file npz)
    if(TARGET fuzz_${h})
      list(APPEND _targets fuzz_${h})
    endif()
  endforeach()
  # Built (so the coverage check sees otdf/mpi compiled), not run: it needs mpirun, and Open
  # MPI's own allocations would make LSan fail it.
  if(TARGET mpi_scores)
    list(APPEND _targets mpi_scores)
  endif()
  add_custom_target(otdf_sanitizer_suite)
  add_dependencies(otdf_sanitizer_suite ${_targets})
  foreach(_list targets tests)
    string(REPLACE ";" "\n" _lines "${_${_list}}")
    file(WRITE ${CMAKE_BINARY_DIR}/sanitizer_${_list}.txt "${_lines}\n")
  endforeach()
endif()

# Command-line and packaging tests are shell/python drivers in tests/cli and tests/consumer.
# Only with the program (a configuration without HDF5 or the io component has none).
if(TARGET otdf_cli)
  file(GLOB _cli CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.sh)
endif()
foreach(script IN LISTS _cli)
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli_${name} COMMAND bash ${script})
  set_tests_properties(cli_${name} PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77 ENVIRONMENT
    "OMP_WAIT_POLICY=PASSIVE;OTDF_BIN=${CMAKE_BINARY_DIR}/bin;OTDF_SOURCE_DIR=${OTDF_SOURCE_DIR};OTDF_SHARED_DEFAULT=${OTDF_SHARED_DEFAULT};OTDF_BINARY_DIR=${CMAKE_BINARY_DIR}")
endforeach()

# The Python module (examples/python): each tests/python/test_*.py is one pytest run with
# build/python on PYTHONPATH, registered only when the module is built: an import failure is a
# test failure, not a skip. Shell tests that skip as a whole exit 77 (ctest: Skipped).
if(TARGET otdf_python)
  file(GLOB _py CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
  foreach(script IN LISTS _py)
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME python_${name} COMMAND ${PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${script})
    set_tests_properties(python_${name} PROPERTIES TIMEOUT 300 ENVIRONMENT
      "OMP_WAIT_POLICY=PASSIVE;PYTHONPATH=${CMAKE_BINARY_DIR}/python;OTDF_BIN=${CMAKE_BINARY_DIR}/bin;OTDF_SOURCE_DIR=${OTDF_SOURCE_DIR};OTDF_SHARED_DEFAULT=${OTDF_SHARED_DEFAULT}")
  endforeach()
endif()

# Portable mode (OTDF_PORTABLE): a probe built for SSE2 and for this host's widest ISA gives
# the same hash; without portable mode the hashes differ (the control). Four small builds.
add_test(NAME portable_isa_independent
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/portable/run.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/portable-test)
set_tests_properties(portable_isa_independent PROPERTIES TIMEOUT 900)

if(TARGET otdf_hdf5 AND TARGET otdf_io)  # the consumer project asks for these components
  add_test(NAME consumer_find_package
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/consumer-test)
  set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 600)
endif()

# ---- LEMON (test-only): independent network simplex for the exact-OT cross-check ---------
# Only ot_test_exact_lemon links it; without LEMON the test compiles and skips itself.
find_package(lemon ${OTDF_FIND_MODE} CONFIG)
if(TARGET ot_test_exact_lemon AND lemon_FOUND)
  target_include_directories(ot_test_exact_lemon SYSTEM PRIVATE ${LEMON_INCLUDE_DIRS})
  target_link_libraries(ot_test_exact_lemon PRIVATE ${LEMON_LIBRARIES})
  target_compile_definitions(ot_test_exact_lemon PRIVATE OTDF_HAVE_LEMON=1)
endif()

# The official-code checker's own self-test (tests/reference): traces made by the official
# PyTorch OTDF pass, traces of wrong forms fail. Skips itself without ../shared.
add_test(NAME reference_checker_selftest COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reference/test_checker_selftest.sh)
set_tests_properties(reference_checker_selftest PROPERTIES TIMEOUT 1200 SKIP_RETURN_CODE 77 ENVIRONMENT
  "OMP_NUM_THREADS=1;OTDF_SHARED_DEFAULT=${OTDF_SHARED_DEFAULT};SELFTEST_MAIN=--steps 8 --pretrain 20")
# The two PyTorch oracles are the longest tests (about 350 s and 240 s in CI): a high COST makes
# `ctest -j2` start them first, so the rest of the suite runs beside them instead of after them.
set_tests_properties(reference_checker_selftest PROPERTIES COST 900)
if(TEST cli_test_official_trace)
  # 330 s beside the rest of the suite on a 2-core machine since it replays a 520-step Hopper
  # run twice (session 15): more room than the other scripts' 900 s.
  set_tests_properties(cli_test_official_trace PROPERTIES COST 1000 TIMEOUT 1500)
endif()

# The layer rule of docs/architecture.md: headers include only their own folder and lower
# layers, and only data/ reaches xtensor. The checker's self-test plants violations.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME architecture_layers
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_layers.py ${PROJECT_SOURCE_DIR}/include)
add_test(NAME architecture_layers_selftest
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_layers.py --selftest)
# Only agents.cpp and cmd_train.cpp of the otdf program compile the agent types (build time).
add_test(NAME architecture_program_includes
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_program_includes.py
          ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/examples)
add_test(NAME architecture_program_includes_selftest
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_program_includes.py --selftest)
# The unity builds of the layers' tests: each test file keeps its code in its own namespace.
add_test(NAME architecture_test_namespaces
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_test_namespaces.py ${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME architecture_test_namespaces_selftest
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_test_namespaces.py --selftest)
