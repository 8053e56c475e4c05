# Mechanics: the TL-SPH solver, its constitutive laws and static solver (sub-plug-ins), cavities,
# strain lines, the reduced 0D ventricle, and tracked points (the fit's objective).
foreach(law guccione neo_hookean holzapfel_ogden svk linear)
  cardiosph_add_plugin(mech/law_${law} SOURCES law_${law}/law_${law}.c)
endforeach()
cardiosph_add_plugin(mech/tlsph SOURCES tlsph/tlsph.c tlsph/forces.c tlsph/integrate.c
                     tlsph/modes.c tlsph/viscous.c tlsph/newton.c)
# The pair loops' sqrt inline, without a call for errno (nothing here reads errno).
target_compile_options(plugin_mech_tlsph PRIVATE -fno-math-errno)
# The static solver: PETSc (and MPI under it) are loaded only by scenes that name it. Linked
# -z nodelete: PETSc and MPI, once initialised, stay for the process (static_newton.c).
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc)
find_package(MPI REQUIRED COMPONENTS C)
cardiosph_add_plugin(mech/static_newton SOURCES static_newton/static_newton.c)
target_link_libraries(plugin_mech_static_newton PRIVATE PkgConfig::PETSC MPI::MPI_C)
target_link_options(plugin_mech_static_newton PRIVATE -Wl,-z,nodelete)
cardiosph_add_plugin(mech/cavity SOURCES cavity/cavity.c ../common/beat.c)
cardiosph_add_plugin(mech/sphere0d SOURCES sphere0d/sphere0d.c ../common/beat.c)
cardiosph_add_plugin(mech/material_regions SOURCES material_regions/material_regions.c)
cardiosph_add_plugin(mech/strain_lines SOURCES strain_lines/strain_lines.c)
cardiosph_add_plugin(mech/point_tracks SOURCES point_tracks/point_tracks.c)
