# All benchmarks live in one binary, build/bin/otdf_bench (Google Benchmark, JSON via
# --benchmark_format=json). Each benchmarks/bench_*.cpp registers its own cases; bench_main.cpp
# is main() (the otdf program's OpenMP wait policy, then Google Benchmark's driver).
find_package(benchmark REQUIRED)
file(GLOB _bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
add_executable(otdf_bench ${_bench_srcs})
target_link_libraries(otdf_bench PRIVATE otdf otdf_build_flags benchmark::benchmark)
if(TARGET otdf_hdf5)
  target_link_libraries(otdf_bench PRIVATE otdf_hdf5)
endif()
if(TARGET otdf_mujoco)
  target_link_libraries(otdf_bench PRIVATE otdf_mujoco)
  target_compile_definitions(otdf_bench PRIVATE OTDF_HAVE_MUJOCO=1)
endif()
