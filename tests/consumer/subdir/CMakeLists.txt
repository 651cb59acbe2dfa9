# A downstream project that vendors otdf with add_subdirectory.
cmake_minimum_required(VERSION 3.25)
project(otdf_subdir_consumer LANGUAGES CXX)
add_subdirectory(${OTDF_SOURCE} otdf-build)
add_executable(consumer ../main.cpp)
target_link_libraries(consumer PRIVATE otdf::otdf)
