#!/usr/bin/python3
"""Writes scenes/data/lv_beat_base_track.csv, the tracked base points of
scenes/lv_beat_tagged.yaml: 12 points on the epicardial and 12 on the endocardial rim of the
lv_beat ellipsoid's base (z = 17.5 mm; radii 33.9 and 23.4 mm), descending 5 mm along the long
axis during each systole, dz = -5 mm sin^2(pi (t mod 0.8 - 0.1) / 0.4) for t mod 0.8 in
[0.1, 0.5] s, every 10 ms over two beats. Rows: point, t (s), x, y, z (m).

usage: tools/make_base_track.py > scenes/data/lv_beat_base_track.csv
"""
import math

print("# The base's tracked points for scenes/lv_beat_tagged.yaml (tools/make_base_track.py):")
print("# 12 on the epicardial and 12 on the endocardial rim at z = 17.5 mm, descending 5 mm")
print("# along the long axis during each systole, every 10 ms.")
print("point,t,x,y,z")
points = [(r * math.cos(2 * math.pi * k / 12), r * math.sin(2 * math.pi * k / 12), 17.5e-3)
          for r in (33.9e-3, 23.4e-3) for k in range(12)]
for frame in range(161):
    t = 0.01 * frame
    tb = t % 0.8
    s = math.sin(math.pi * (tb - 0.1) / 0.4) ** 2 if 0.1 <= tb <= 0.5 else 0.0
    for i, (x, y, z) in enumerate(points):
        print("%d,%.3f,%.6e,%.6e,%.6e" % (i, t, x, y, z - 5e-3 * s))
