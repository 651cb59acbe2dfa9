cmake_minimum_required(VERSION 3.25)
project(otdf VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Cross-domain offline RL with optimal-transport data filtering (header-only)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(OTDF_IS_TOP_LEVEL ${PROJECT_IS_TOP_LEVEL})
option(OTDF_BUILD_TESTS      "Build the doctest suite"                  ${OTDF_IS_TOP_LEVEL})
option(OTDF_BUILD_EXAMPLES   "Build the otdf program and examples"      ${OTDF_IS_TOP_LEVEL})
option(OTDF_BUILD_BENCHMARKS "Build build/bin/otdf_bench"               ${OTDF_IS_TOP_LEVEL})
option(OTDF_NATIVE  "Compile programs and benchmarks with -march=native" ON)
# Portable arithmetic: results that do not depend on the host's vector width or cache sizes
# (docs/architecture.md, "Reproducibility"). Overrides OTDF_NATIVE while it is on, without
# changing the cached option (turning OTDF_PORTABLE off again brings -march=native back).
option(OTDF_PORTABLE "Host-independent arithmetic: fixed baseline ISA, no SIMD reordering, fixed GEMM blocking" OFF)
set(OTDF_USE_NATIVE ${OTDF_NATIVE})
if(OTDF_PORTABLE AND OTDF_NATIVE)
  message(STATUS "otdf: OTDF_PORTABLE=ON overrides OTDF_NATIVE (no -march=native)")
  set(OTDF_USE_NATIVE OFF)
endif()
if(DEFINED ENV{CI})
  set(_otdf_werror_default ON)
else()
  set(_otdf_werror_default OFF)
endif()
option(OTDF_WERROR "Treat warnings as errors in project targets" ${_otdf_werror_default})
# Every optional component (HDF5, MuJoCo, MPI, io, the Python module, LEMON for a test) is
# required: on in CI, where a missing library must fail the configure rather than silently drop
# the tests that need it.
option(OTDF_REQUIRE_COMPONENTS "Fail the configure when an optional component's library is missing" ${_otdf_werror_default})
if(OTDF_REQUIRE_COMPONENTS)
  set(OTDF_FIND_MODE REQUIRED)
else()
  set(OTDF_FIND_MODE QUIET)
endif()
# ASan + UBSan on every project target (tests, programs, benchmarks): scripts/sanitize.sh.
option(OTDF_SANITIZE "Build project targets with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# The loader fuzz harnesses of tests/fuzz (on by default in the sanitizer build).
option(OTDF_BUILD_FUZZ "Build the loader fuzz harnesses and their ctest runs (tests/fuzz)" ${OTDF_SANITIZE})

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# include/otdf/version.hpp states the version in code (every file otdf writes records it):
# it must be this project's version, or a version bump would go unnoticed there.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/include/otdf/version.hpp _otdf_version_hpp)
if(NOT _otdf_version_hpp MATCHES "version_string = \"${PROJECT_VERSION}\"")
  message(FATAL_ERROR "include/otdf/version.hpp does not say version ${PROJECT_VERSION} (project(VERSION)); update both")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(xtensor REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)

# ---- core: header-only, Eigen + xtensor + OpenMP ---------------------------------------
add_library(otdf INTERFACE)
add_library(otdf::otdf ALIAS otdf)
target_include_directories(otdf INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(otdf INTERFACE cxx_std_20)
target_link_libraries(otdf INTERFACE Eigen3::Eigen xtensor OpenMP::OpenMP_CXX)
set_target_properties(otdf PROPERTIES EXPORT_NAME otdf)

# ---- component: HDF5 (D4RL datasets) ---------------------------------------------------
find_package(HDF5 COMPONENTS C ${OTDF_FIND_MODE})
if(HDF5_FOUND)
  # zlib inflates/deflates .npz archives (data/array_file.hpp); Debian's libhdf5-dev pulls it in.
  find_package(ZLIB REQUIRED)
  add_library(otdf_hdf5 INTERFACE)
  add_library(otdf::hdf5 ALIAS otdf_hdf5)
  target_link_libraries(otdf_hdf5 INTERFACE otdf hdf5::hdf5 ZLIB::ZLIB)
  set_target_properties(otdf_hdf5 PROPERTIES EXPORT_NAME hdf5)
  list(APPEND OTDF_COMPONENT_TARGETS otdf_hdf5)
endif()

# ---- component: MuJoCo (environments) --------------------------------------------------
find_package(mujoco ${OTDF_FIND_MODE})
if(mujoco_FOUND)
  add_library(otdf_mujoco INTERFACE)
  add_library(otdf::mujoco ALIAS otdf_mujoco)
  target_link_libraries(otdf_mujoco INTERFACE otdf mujoco::mujoco)
  set_target_properties(otdf_mujoco PROPERTIES EXPORT_NAME mujoco)
  list(APPEND OTDF_COMPONENT_TARGETS otdf_mujoco)
endif()

# ---- component: MPI (scoring over the ranks of a communicator: otdf/mpi/) -------------
# The C API only (MPI's C++ bindings are deprecated and not used).
find_package(MPI COMPONENTS C ${OTDF_FIND_MODE})
if(MPI_C_FOUND)
  add_library(otdf_mpi INTERFACE)
  add_library(otdf::mpi ALIAS otdf_mpi)
  target_link_libraries(otdf_mpi INTERFACE otdf MPI::MPI_C)
  # Keep mpi.h from pulling in the C++ bindings (they need libmpi_cxx).
  target_compile_definitions(otdf_mpi INTERFACE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  set_target_properties(otdf_mpi PROPERTIES EXPORT_NAME mpi)
  list(APPEND OTDF_COMPONENT_TARGETS otdf_mpi)
endif()

# ---- component: io (the run-directory format: YAML run configs, progress.csv, summary.json)
# io/svg.hpp needs nothing beyond the core; io/config.hpp, io/csv.hpp and io/json.hpp need
# yaml-cpp and nlohmann-json, which this component brings.
find_package(yaml-cpp ${OTDF_FIND_MODE})
find_package(nlohmann_json ${OTDF_FIND_MODE})
if(yaml-cpp_FOUND AND nlohmann_json_FOUND)
  add_library(otdf_io INTERFACE)
  add_library(otdf::io ALIAS otdf_io)
  target_link_libraries(otdf_io INTERFACE otdf yaml-cpp nlohmann_json::nlohmann_json)
  set_target_properties(otdf_io PROPERTIES EXPORT_NAME io)
  list(APPEND OTDF_COMPONENT_TARGETS otdf_io)
endif()

# ---- project-internal build settings (never exported) ----------------------------------
add_library(otdf_build_flags INTERFACE)
target_compile_options(otdf_build_flags INTERFACE -Wall -Wextra $<$<BOOL:${OTDF_WERROR}>:-Werror>
  # GCC 12 reports false (maybe-)uninitialized warnings inside its own AVX-512 intrinsics
  # (_mm512_undefined_*, GCC bug 105593, fixed in 13) when Eigen's kernels are inlined.
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-maybe-uninitialized -Wno-uninitialized>)
if(OTDF_USE_NATIVE)
  target_compile_options(otdf_build_flags INTERFACE -march=native)
endif()
if(OTDF_PORTABLE)
  # -ffp-contract=off: no a*b+c fused by the compiler (FMA exists only on some hosts).
  # EIGEN_DONT_VECTORIZE: Eigen's reductions and kernels otherwise sum in packet-width order.
  # Fixed blocking: Eigen otherwise sizes GEMM panels from the CPU's queried cache sizes.
  # OTDF_PORTABLE_ARCH: the baseline target (override it; tests/portable/run.sh adds -march).
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    set(_otdf_portable_arch -march=x86-64)
  endif()
  set(OTDF_PORTABLE_ARCH "${_otdf_portable_arch}" CACHE STRING "Target flags of the OTDF_PORTABLE build")
  target_compile_options(otdf_build_flags INTERFACE ${OTDF_PORTABLE_ARCH} -ffp-contract=off)
  target_compile_definitions(otdf_build_flags INTERFACE OTDF_PORTABLE=1 EIGEN_DONT_VECTORIZE=1
    EIGEN_TEST_SPECIFIC_BLOCKING_SIZES=1 EIGEN_TEST_SPECIFIC_BLOCKING_SIZE_K=256
    EIGEN_TEST_SPECIFIC_BLOCKING_SIZE_M=512 EIGEN_TEST_SPECIFIC_BLOCKING_SIZE_N=2048)
endif()
if(OTDF_SANITIZE)
  # -O1 -g after the build type's flags: stacks stay readable, the suite stays fast enough.
  # -fno-sanitize-recover: a UBSan finding aborts the test instead of printing and passing.
  set(_otdf_san -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  target_compile_options(otdf_build_flags INTERFACE ${_otdf_san} -fno-omit-frame-pointer -O1 -g)
  target_link_options(otdf_build_flags INTERFACE ${_otdf_san})
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(OTDF_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(OTDF_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(OTDF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- what this configuration builds (components are optional: say which are missing) ----
set(_otdf_summary "")
foreach(_c hdf5 mujoco mpi io)
  if(TARGET otdf_${_c})
    string(APPEND _otdf_summary " ${_c}=ON")
  else()
    string(APPEND _otdf_summary " ${_c}=OFF")
  endif()
endforeach()
message(STATUS "otdf components:${_otdf_summary} (missing ones: install libhdf5-dev, libmujoco-dev, "
               "libopenmpi-dev, libyaml-cpp-dev + nlohmann-json3-dev; scripts/install-deps.sh installs all)")
if(OTDF_BUILD_EXAMPLES AND NOT TARGET otdf_cli)
  message(STATUS "otdf: not built: the otdf program, its CLI tests and the Python module (they need hdf5 and io)")
endif()

# ---- install + package config ----------------------------------------------------------
install(DIRECTORY include/otdf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Core and each component get their own export file, so a consumer only needs the system
# libraries of the components it asks for: find_package(otdf REQUIRED COMPONENTS hdf5 mujoco).
install(TARGETS otdf EXPORT otdfTargets)
install(EXPORT otdfTargets NAMESPACE otdf:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/otdf)
foreach(_t IN LISTS OTDF_COMPONENT_TARGETS)
  string(REPLACE "otdf_" "" _c ${_t})
  install(TARGETS ${_t} EXPORT otdf-${_c}Targets)
  install(EXPORT otdf-${_c}Targets NAMESPACE otdf:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/otdf)
endforeach()
configure_package_config_file(cmake/otdfConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/otdfConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/otdf)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/otdfConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/otdfConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/otdfConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/otdf)
