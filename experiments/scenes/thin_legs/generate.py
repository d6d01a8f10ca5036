#!/usr/bin/env python3
"""thin_legs (validation): thin occluders.

A closed room 4 x 2.7 x 3.5 m under one 0.6 x 0.6 m ceiling emitter: a table (a
1.2 x 0.7 m top 3 cm thick, top face at 0.75 m, on four 4 x 4 cm legs), a stool (a
0.35 x 0.35 m seat 3 cm thick at 0.45 m on four 3 x 3 cm legs) and a 2 cm slab
shelf fixed to the right wall at 1.2 m (its wall face omitted). The legs and the
slab edges cast thin shadows; the legs' tops are omitted (they lie on the
undersides of the seat and the table top).
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D = 4.0, 2.7, 3.5
    s = og.Scene("thin_legs", "thin occluders: a table with a 3 cm top on 4 x 4 cm legs, a stool with thin legs and "
                 "a 2 cm wall shelf under a ceiling emitter.", "validation",
                 notes=["Room 4 x 2.7 x 3.5 m; light x 1.8-2.4, z 1.2-1.8; table x 1.2-2.4, z 1.2-1.9; "
                        "stool x 2.8-3.15, z 2.0-2.35; shelf x 3.7-4.0, y 1.2-1.22, z 1.0-2.2."])
    s.diffuse(wall=(0.70, 0.70, 0.68), floor=(0.60, 0.58, 0.55), ceiling=(0.80, 0.80, 0.80),
              wood=(0.60, 0.45, 0.30), metal=(0.35, 0.35, 0.38), shelf=(0.70, 0.70, 0.70))
    s.emitter("light", (15.0, 14.5, 13.0))
    og.closed_room(s, W, H, D, insets=[og.inset("ceiling", x=(1.8, 2.4), z=(1.2, 1.8))])
    s.add_table("table", "wood", "wood", og.table_faces(1.2, 2.4, 1.2, 1.9, 0.75, 0.03, 0.04, 0.05))
    s.add_table("stool", "wood", "metal", og.table_faces(2.8, 3.15, 2.0, 2.35, 0.45, 0.03, 0.03, 0.02))
    s.add_parts("shelf", "shelf", og.box(3.7, 4.0, 1.2, 1.22, 1.0, 2.2, omit=("right",)), "top", "bottom")
    s.set_camera((1.6, 1.6, 3.4), (2.55, 0.7, 1.4), fov=70)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
