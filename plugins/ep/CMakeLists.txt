# Electrophysiology.
cardiosph_add_plugin(ep/mitchell_schaeffer SOURCES
  mitchell_schaeffer/mitchell_schaeffer.c mitchell_schaeffer/operator.c)
