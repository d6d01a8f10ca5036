#!/usr/bin/env python3
"""mixed_room (validation): the held-out mix of every failure.

A closed room 5 x 2.7 x 4 m (back wall z = 0, left wall x = 0), 117 polygons:

* narrow gaps: a tall cabinet (0.6 x 2.0 x 0.5 m) 5 cm in front of the back wall
  and 10 cm from the right wall;
* coplanar neighbours: a floor of 8 x 5 coplanar tiles alternating reflectance
  0.15 (floor_dark) and 0.7 (floor_light);
* rotation: a box rotated 30 degrees about the vertical;
* thin occluders: a table (3 cm top on 4 x 4 cm legs) and a stool (3 x 3 cm legs);
* a slab 3 cm thick leaning at 60 degrees against the back wall;
* two emitters of different colour: a warm ceiling panel (light_ceiling, flush in
  the ceiling, whose other eight grid cells are the surface ceiling) and a cool
  panel flush in the left wall (light_wall).
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D = 5.0, 2.7, 4.0
    NX, NZ = 8, 5
    s = og.Scene("mixed_room", "the held-out mix: a cabinet in narrow gaps, a two-reflectance tiled floor, "
                 "a rotated box, a table and stool on thin legs, a leaning slab, two emitters of different colour.",
                 "validation",
                 notes=["Room 5 x 2.7 x 4 m; cabinet x 4.3-4.9, z 0.05-0.55; floor tiles 0.625 x 0.8 m, tile (i, j) "
                        "light when i + j is even; light_ceiling x 2.2-2.9, z 1.6-2.2; light_wall (x = 0) "
                        "y 1.1-1.6, z 0.9-1.6."])
    s.diffuse(wall=(0.70, 0.70, 0.68), ceiling=(0.80, 0.80, 0.80), tile_dark=(0.15, 0.14, 0.13),
              tile_light=(0.70, 0.70, 0.66), cabinet=(0.62, 0.48, 0.34), box=(0.30, 0.45, 0.60),
              wood=(0.60, 0.45, 0.30), metal=(0.35, 0.35, 0.38), slab=(0.55, 0.55, 0.60))
    s.emitter("light_warm", (14.0, 11.0, 7.0))
    s.emitter("light_cool", (6.0, 9.0, 16.0))
    # the floor: NX x NZ tiles of two reflectances, in place of the room's floor
    og.checkerboard(s, W, D, NX, NZ, ("floor_light", "tile_light"), ("floor_dark", "tile_dark"))
    og.closed_room(s, W, H, D, faces=("ceiling",) + og.WALLS, unmerged=("ceiling",),
                   extra=("floor_light", "floor_dark"),
                   insets=[og.inset("ceiling", "light_ceiling", "light_warm", x=(2.2, 2.9), z=(1.6, 2.2)),
                           og.inset("left", "light_wall", "light_cool", y=(1.1, 1.6), z=(0.9, 1.6))])

    s.add_faces("cabinet", "cabinet", og.box(4.3, 4.9, 0.0, 2.0, 0.05, 0.55, omit=("bottom",)))
    s.add_faces("rot_box", "box", og.ybox(3.3, 1.5, 0.7, 0.5, 0.0, 0.6, 30.0))
    s.add_table("table", "wood", "wood", og.table_faces(1.4, 2.6, 1.9, 2.6, 0.75, 0.03, 0.04, 0.05))
    s.add_table("stool", "wood", "metal", og.table_faces(3.6, 3.95, 2.3, 2.65, 0.45, 0.03, 0.03, 0.02))
    s.add_parts("slab", "slab", og.leaning_slab(0.6, 1.2, 1.2, 0.03, 60.0), "upper", "under")
    s.set_camera((1.6, 2.0, 3.95), (2.4, 0.7, 1.0), fov=76)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
