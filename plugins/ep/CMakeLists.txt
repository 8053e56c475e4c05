# Electrophysiology. The diffusion operator is plugins/common/diffusion.c, which
# geometry/laplace_frame compiles in as well.
cardiosph_add_plugin(ep/mitchell_schaeffer SOURCES mitchell_schaeffer/mitchell_schaeffer.c
  ../common/diffusion.c)
