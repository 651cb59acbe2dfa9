find_package(CLI11 REQUIRED)
if(TARGET otdf_hdf5)
  file(GLOB _otdf_cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/otdf/*.cpp)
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
  # `cmake --install` puts the program in PREFIX/bin next to the headers and package files
  # (OPTIONAL: a build that skipped the program still installs the library).
  # Linked with its install RPATH (the system library directories it links from, e.g. Debian's
  # hdf5/serial): nothing to rewrite at install, and the installed copy finds the same libraries.
  set_target_properties(otdf_cli PROPERTIES BUILD_WITH_INSTALL_RPATH ON INSTALL_RPATH_USE_LINK_PATH ON)
  install(TARGETS otdf_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} OPTIONAL)
endif()

# Library examples (no MuJoCo, no HDF5): custom cost, swapped backbone/solver, user data,
# a user-defined behavior model.
foreach(_ex custom_cost exact_solver swap_backbone user_data custom_behavior)
  add_executable(example_${_ex} ${CMAKE_CURRENT_SOURCE_DIR}/${_ex}.cpp)
  target_link_libraries(example_${_ex} PRIVATE otdf otdf_build_flags)
endforeach()
