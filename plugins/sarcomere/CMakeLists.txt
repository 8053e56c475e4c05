# Active contraction: every plug-in that provides the active fibre stress sigma_1D.
cardiosph_add_plugin(sarcomere/bestel_clement_sorine
  SOURCES bestel_clement_sorine/bestel_clement_sorine.c)
cardiosph_add_plugin(sarcomere/prescribed SOURCES prescribed/prescribed.c ../common/curve.c)
