#!/usr/bin/env python3
"""gap_slot (validation): narrow gaps.

A closed room 4 x 2.7 x 3.5 m (back wall z = 0). A tall thin slab (1.2 m wide,
2.0 m high, 4 cm thick) stands on the floor 2 cm in front of the back wall; a
second solid (a 1.0 x 1.4 x 0.5 m block) stands 8 cm in front of the slab's other
face. The only emitter is in the front wall, on the far side, facing the slab: the
2 cm slot (slab_back and the back wall behind it) and the 8 cm slot (slab_front
below 1.4 m, block_back) receive only interreflected light.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D = 4.0, 2.7, 3.5
    s = og.Scene("gap_slot", "narrow gaps: a thin slab 2 cm from the back wall and a block 8 cm in front of the slab, "
                 "lit from the front wall.", "validation",
                 notes=["Room 4 x 2.7 x 3.5 m; slab x 1.4-2.6, z 0.02-0.06, height 2.0; block x 1.5-2.5, "
                        "z 0.14-0.64, height 1.4; light in the front wall (z = 3.5) x 1.6-2.4, y 1.2-1.7."])
    s.diffuse(wall=(0.70, 0.70, 0.68), floor=(0.50, 0.48, 0.45), ceiling=(0.80, 0.80, 0.80),
              slab=(0.65, 0.65, 0.60), block=(0.55, 0.60, 0.65))
    s.emitter("light", (12.0, 12.0, 11.0))
    og.closed_room(s, W, H, D, insets=[og.inset("front", x=(1.6, 2.4), y=(1.2, 1.7))])
    s.add_faces("slab", "slab", og.box(1.4, 2.6, 0.0, 2.0, 0.02, 0.06, omit=("bottom",)))
    s.add_faces("block", "block", og.box(1.5, 2.5, 0.0, 1.4, 0.14, 0.64, omit=("bottom",)))
    s.set_camera((3.2, 2.4, 2.5), (1.9, 0.9, 0.2), fov=55)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
