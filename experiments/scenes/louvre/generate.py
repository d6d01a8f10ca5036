#!/usr/bin/env python3
"""louvre (tuning): thin occluders.

A closed room 3.6 x 2.7 x 3.2 m. Nine parallel slats, each a thin solid 2 cm thick
(along z), 10 cm tall and 1.6 m long (along x), hang horizontally side by side at
9 cm pitch (7 cm clear between them), bottoms at y = 1.2 m, below a narrow ceiling
emitter (1.5 m along the slats by 8 cm across them). Each slat keeps all six
faces (top, bottom, both long sides, both ends). Through the 7 cm slots the light
casts a structured penumbra of stripes on the floor below, which is its own
surface (floor_under_louvre, 2.0 x 1.6 m centred under the louvre) so that
per-surface errors see it.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402

N_SLATS = 9
PITCH = 0.09
THICK = 0.02
SLAT_H = 0.10
Y0 = 1.2


def build():
    W, H, D = 3.6, 2.7, 3.2
    cx, cz = 1.8, 1.6
    s = og.Scene("louvre", "thin occluders: a louvre of nine 2 cm slats at 9 cm pitch below a narrow ceiling "
                 "emitter casts a striped penumbra on the floor.", "tuning",
                 notes=["Room 3.6 x 2.7 x 3.2 m; slats x 1.0-2.6, y 1.2-1.3, centred on z = 1.6; "
                        "light x 1.05-2.55, z 1.56-1.64 in the ceiling."])
    s.diffuse(wall=(0.50, 0.50, 0.48), floor=(0.60, 0.58, 0.55), ceiling=(0.60, 0.60, 0.60), slat=(0.55, 0.55, 0.58))
    s.emitter("light", (50.0, 48.0, 44.0))
    fx, fz = (0.8, 2.8), (0.8, 2.4)
    lx, lz = (1.05, 2.55), (1.56, 1.64)
    # the floor: a hole for floor_under_louvre
    floor_rest, floor_hole = og.aa_tiling("y", 0.0, +1, {"z": (0.0, D), "x": (0.0, W)}, holes=[{"x": fx, "z": fz}])
    s.add("floor", "floor", floor_rest)
    s.add("floor_under_louvre", "floor", floor_hole)
    ceil_rest, ceil_hole = og.aa_tiling("y", H, -1, {"z": (0.0, D), "x": (0.0, W)}, holes=[{"x": lx, "z": lz}])
    s.add("ceiling", "ceiling", ceil_rest)
    s.add("light", "light", ceil_hole)
    og.closed_room(s, W, H, D, faces=og.WALLS, extra=("floor", "floor_under_louvre", "ceiling", "light"))

    group = {"top": "slat_tops", "bottom": "slat_bottoms", "back": "slat_sides_back",
             "front": "slat_sides_front", "left": "slat_ends", "right": "slat_ends"}
    for i in range(N_SLATS):
        zc = cz + (i - (N_SLATS - 1) / 2.0) * PITCH
        z0, z1 = round(zc - THICK / 2, 6), round(zc + THICK / 2, 6)
        s.add_faces("", "slat", og.box(1.0, 2.6, Y0, Y0 + SLAT_H, z0, z1), group=group)
    s.set_camera((1.8, 2.0, 3.1), (1.8, 0.0, 1.4), fov=60)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
