# The portable-mode probe as its own project over the otdf source tree, so run.sh can build it
# with any OTDF_PORTABLE / target flags: cmake -S tests/portable -DOTDF_SOURCE=<otdf> ...
cmake_minimum_required(VERSION 3.25)
project(otdf_portable_probe LANGUAGES C CXX)
set(OTDF_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(OTDF_BUILD_EXAMPLES OFF CACHE BOOL "" FORCE)
set(OTDF_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
add_subdirectory(${OTDF_SOURCE} otdf)
add_executable(portable_probe portable_probe.cpp)
target_link_libraries(portable_probe PRIVATE otdf otdf_build_flags)
