# A plug-in built outside the cardiosph tree, against its installed CMake package.
cmake_minimum_required(VERSION 3.20)
project(cardiosph_out_of_tree C)
find_package(cardiosph 0.1 REQUIRED)
cardiosph_add_plugin(oot/weighted_sum SOURCES weighted_sum.c)
cardiosph_add_plugin(mech/law_mooney_rivlin SOURCES law_mooney_rivlin.c)
