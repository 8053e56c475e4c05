# Mechanics: the TL-SPH solver, its constitutive laws (sub-plug-ins) and active stress.
foreach(law guccione neo_hookean holzapfel_ogden svk linear)
  cardiosph_add_plugin(mech/law_${law} SOURCES law_${law}/law_${law}.c)
endforeach()
