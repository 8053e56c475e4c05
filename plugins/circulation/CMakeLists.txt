# Circulation models: providers of cavity pressures (csph_pressure).
cardiosph_add_plugin(circulation/prescribed SOURCES prescribed/prescribed.c ../common/curve.c)
cardiosph_add_plugin(circulation/closed_loop SOURCES closed_loop/closed_loop.c ../common/beat.c)
cardiosph_add_plugin(circulation/windkessel SOURCES windkessel/windkessel.c)
