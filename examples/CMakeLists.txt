find_package(CLI11 REQUIRED)
if(TARGET otdf_hdf5)
  file(GLOB _otdf_cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/otdf/*.cpp)
  if(TARGET otdf_mpi)  # compiled with MPI's flags, below
    list(REMOVE_ITEM _otdf_cli_srcs ${CMAKE_CURRENT_SOURCE_DIR}/otdf/mpi_score.cpp)
  endif()
  add_executable(otdf_cli ${_otdf_cli_srcs})
  set_target_properties(otdf_cli PROPERTIES OUTPUT_NAME otdf)
  if(NOT TARGET otdf_io)
    message(FATAL_ERROR "the otdf program needs the otdf::io component (yaml-cpp, nlohmann-json)")
  endif()
  target_link_libraries(otdf_cli PRIVATE otdf otdf_hdf5 otdf_io otdf_build_flags CLI11::CLI11)
  target_compile_definitions(otdf_cli PRIVATE OTDF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(TARGET otdf_mujoco)
    target_link_libraries(otdf_cli PRIVATE otdf_mujoco)
    target_compile_definitions(otdf_cli PRIVATE OTDF_HAVE_MUJOCO=1)
  endif()
  # mpirun -np N otdf score: the chunks split over the ranks (otdf/mpi/score_chunks.hpp).
  # Only mpi_score.cpp sees MPI; the other files keep their flags (and ccache entries).
  if(TARGET otdf_mpi)
    add_library(otdf_cli_mpi OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/otdf/mpi_score.cpp)
    target_link_libraries(otdf_cli_mpi PRIVATE otdf otdf_mpi otdf_build_flags)
    target_compile_definitions(otdf_cli_mpi PRIVATE OTDF_HAVE_MPI=1)
    target_link_libraries(otdf_cli PRIVATE otdf_cli_mpi)
  endif()
endif()

# Library examples (no MuJoCo, no HDF5): custom cost, swapped backbone/solver, user data,
# a user-defined behavior model.
foreach(_ex custom_cost exact_solver swap_backbone user_data custom_behavior)
  add_executable(example_${_ex} ${CMAKE_CURRENT_SOURCE_DIR}/${_ex}.cpp)
  target_link_libraries(example_${_ex} PRIVATE otdf otdf_build_flags)
endforeach()
