#!/usr/bin/env python3
"""rotated_ngons (validation): rotated, non-axis-aligned geometry and non-quad polygons.

A closed room 5 x 2.8 x 4 m under a 0.7 x 0.7 m ceiling emitter, holding:

* rot25_* and rot35_*: boxes rotated 25 and 35 degrees about the vertical axis;
* hex_*: a hexagonal prism (hexagonal top, a 6-gon the loader triangulates) and
  oct_*: a tall octagonal prism rotated 10 degrees (octagonal top);
* slab_*: a 3 cm slab, 1.2 m long and 0.6 m wide, leaning at 60 degrees from the
  floor against the back wall, touching the floor and the wall along one edge each;
* right_wall: tiled by 5 x 3 rectangles each split into two triangles.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D = 5.0, 2.8, 4.0
    s = og.Scene("rotated_ngons", "rotated, non-axis-aligned geometry and non-quad polygons: boxes rotated 25 "
                 "and 35 deg, hexagonal and octagonal prisms, a slab leaning at 60 deg, a wall of triangles.",
                 "validation",
                 notes=["Room 5 x 2.8 x 4 m; light x 2.15-2.85, z 1.65-2.35."])
    s.diffuse(wall=(0.68, 0.68, 0.66), floor=(0.50, 0.47, 0.42), ceiling=(0.80, 0.80, 0.80))
    s.material("tri_wall", (0.60, 0.66, 0.72), comment="the triangulated right wall, bluish")
    s.diffuse(box_a=(0.70, 0.35, 0.25), box_b=(0.30, 0.55, 0.35), prism=(0.70, 0.70, 0.55), slab=(0.55, 0.55, 0.60))
    s.emitter("light", (14.0, 13.5, 12.5))
    # the right wall: a 5 x 3 grid of rectangles, each split into two triangles
    axis, value, sign, ranges = og.room_face(W, H, D, "right")
    cells, _ = og.aa_tiling(axis, value, sign, ranges, tiles={"y": 3, "z": 5}, merge=False)
    og.closed_room(s, W, H, D, insets=[og.inset("ceiling", x=(2.15, 2.85), z=(1.65, 2.35))],
                   mats=dict(og.ROOM_MATERIALS, right="tri_wall"), custom={"right": og.triangulate_quads(cells)})

    s.add_faces("rot25", "box_a", og.ybox(1.1, 1.7, 0.8, 0.6, 0.0, 0.5, 25.0))
    s.add_faces("rot35", "box_b", og.ybox(3.9, 1.1, 0.5, 0.5, 0.0, 1.1, 35.0))
    s.add_faces("hex", "prism", og.prism(2.5, 2.2, 0.35, 6, 0.0, 0.55, phase_deg=0.0))
    s.add_faces("oct", "prism", og.prism(3.6, 2.4, 0.22, 8, 0.0, 1.3, phase_deg=10.0))
    s.add_parts("slab", "slab", og.leaning_slab(1.0, 1.6, 1.2, 0.03, 60.0), "upper", "under")
    s.set_camera((1.4, 1.9, 3.85), (2.9, 0.6, 1.1), fov=72)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
