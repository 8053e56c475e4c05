# Loads an installed plug-in (geometry/box) and the out-of-tree one (oot/weighted_sum).
scene: out_of_tree
geometry: {plugin: geometry/box, size: [2 mm, 2 mm, 2 mm], spacing: 1 mm}
sum: {plugin: oot/weighted_sum, weight: 3}
