# One folder per plug-in, grouped by concept.
add_custom_target(csph_all_plugins)
add_subdirectory(kernels)
add_subdirectory(geometry)
add_subdirectory(ep)
add_subdirectory(mech)
add_subdirectory(sarcomere)
add_subdirectory(bc)
add_subdirectory(circulation)
