#!/usr/bin/env python3
"""gap_cabinet (tuning): narrow gaps.

A closed room 4 x 2.7 x 3.5 m (x: width, y: height, z: depth; the back wall is
z = 0, the left wall x = 0). A tall cabinet 0.6 wide, 2.0 high, 0.5 deep stands on
the floor 5 cm in front of the back wall and 10 cm from the left wall: its back
face (cabinet_back) and its left face (cabinet_left) see only multiply reflected
light through those slots. One ceiling emitter near the room's centre.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D = 4.0, 2.7, 3.5
    s = og.Scene("gap_cabinet", "narrow gaps: a tall cabinet 5 cm from the back wall and 10 cm from the left "
                 "wall; its back and left faces see only interreflected light.", "tuning",
                 notes=["Room 4 x 2.7 x 3.5 m (back wall z = 0, left wall x = 0); cabinet x 0.10-0.70, z 0.05-0.55, "
                        "height 2.0; one 0.6 x 0.6 m ceiling light."])
    s.diffuse(wall=(0.70, 0.69, 0.66), floor=(0.45, 0.40, 0.35), ceiling=(0.80, 0.80, 0.80))
    s.material("cabinet", (0.62, 0.48, 0.34), comment="light wood")
    s.emitter("light", (16.0, 15.0, 13.0))
    og.closed_room(s, W, H, D, insets=[og.inset("ceiling", x=(1.7, 2.3), z=(1.45, 2.05))])
    s.add_faces("cabinet", "cabinet", og.box(0.10, 0.70, 0.0, 2.0, 0.05, 0.55, omit=("bottom",)))
    s.set_camera((1.5, 2.2, 3.35), (0.45, 1.05, 0.3), fov=55)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
