if(TARGET otdf_hdf5)
  find_package(CLI11 REQUIRED)  # the program's command line (Debian: libcli11-dev)
  if(NOT TARGET otdf_io)
    message(FATAL_ERROR "the otdf program needs the otdf::io component (yaml-cpp, nlohmann-json)")
  endif()
  # The agents (explicitly instantiated once, with the loader behind run_policy.hpp), the trainer
  # of `otdf train` and the score dispatch (every cost x solver composition): a static library
  # that the program and the Python module (examples/python) both link, so neither compiles
  # them again. Position-independent for the module.
  set(_otdf_trainer_srcs ${CMAKE_CURRENT_SOURCE_DIR}/otdf/agents.cpp ${CMAKE_CURRENT_SOURCE_DIR}/otdf/cmd_train.cpp
                         ${CMAKE_CURRENT_SOURCE_DIR}/otdf/score_dispatch.cpp)
  add_library(otdf_trainer STATIC ${_otdf_trainer_srcs})
  set_target_properties(otdf_trainer PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(otdf_trainer PUBLIC otdf otdf_hdf5 otdf_io CLI11::CLI11 PRIVATE otdf_build_flags)
  target_compile_definitions(otdf_trainer PUBLIC OTDF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(TARGET otdf_mujoco)
    target_link_libraries(otdf_trainer PUBLIC otdf_mujoco)
    target_compile_definitions(otdf_trainer PUBLIC OTDF_HAVE_MUJOCO=1)
  endif()
  file(GLOB _otdf_cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/otdf/*.cpp)
  list(REMOVE_ITEM _otdf_cli_srcs ${_otdf_trainer_srcs})
  if(TARGET otdf_mpi)  # compiled with MPI's flags, below
    list(REMOVE_ITEM _otdf_cli_srcs ${CMAKE_CURRENT_SOURCE_DIR}/otdf/mpi_score.cpp)
  endif()
  add_executable(otdf_cli ${_otdf_cli_srcs})
  # One translation unit (unity build): every command file instantiates the same CLI11,
  # yaml-cpp, nlohmann-json and Eigen code, which is then compiled once.
  set_target_properties(otdf_cli PROPERTIES OUTPUT_NAME otdf UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
  target_link_libraries(otdf_cli PRIVATE otdf_trainer otdf_build_flags)
  # `cmake --install` puts the program in PREFIX/bin next to the headers and package files
  # (OPTIONAL: a build that skipped the program still installs the library).
  # Linked with its install RPATH (the system library directories it links from, e.g. Debian's
  # hdf5/serial): nothing to rewrite at install, and the installed copy finds the same libraries.
  set_target_properties(otdf_cli PROPERTIES BUILD_WITH_INSTALL_RPATH ON INSTALL_RPATH_USE_LINK_PATH ON)
  install(TARGETS otdf_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} OPTIONAL)

  # mpirun -np N otdf score: the chunks split over the ranks (otdf/mpi/score_chunks.hpp).
  # Only mpi_score.cpp sees MPI; the other files keep their flags (and ccache entries).
  if(TARGET otdf_mpi)
    add_library(otdf_cli_mpi OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/otdf/mpi_score.cpp)
    target_link_libraries(otdf_cli_mpi PRIVATE otdf otdf_mpi otdf_build_flags)
    target_compile_definitions(otdf_cli_mpi PRIVATE OTDF_HAVE_MPI=1)
    target_link_libraries(otdf_cli PRIVATE otdf_cli_mpi)
  endif()

  # The Python module `otdf` (pybind11 from Debian): build/python/otdf.
  add_subdirectory(python)
endif()

# Library examples (no MuJoCo, no HDF5): custom cost, swapped backbone/solver, user data,
# a user-defined behavior model.
foreach(_ex custom_cost exact_solver swap_backbone user_data custom_behavior)
  add_executable(example_${_ex} ${CMAKE_CURRENT_SOURCE_DIR}/${_ex}.cpp)
  target_link_libraries(example_${_ex} PRIVATE otdf otdf_build_flags)
endforeach()
