foreach(k wendland_c2 cubic_spline gaussian mueller_viscosity)
  cardiosph_add_plugin(kernels/${k} SOURCES ${k}/${k}.c)
endforeach()
