#!/usr/bin/env python3
"""checker_tiles (validation): coplanar neighbours of very different reflectance.

A closed room 4 x 2.7 x 4 m. The floor is 8 x 8 coplanar 0.5 m tiles alternating
reflectance 0.05 (floor_dark) and 0.8 (floor_light); the ceiling is 8 x 8 tiles
too, two of which are emitters (the surface light) flush in it, the other 62 the
surface ceiling. Neighbouring tiles share edges exactly; a solver that averages
radiosity across coplanar neighbours, or meshes across tile edges, blurs the
checkerboard.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402

N = 8
LIGHT_TILES = [(2, 3), (5, 5)]  # (i along x, j along z)


def build():
    W, H, D = 4.0, 2.7, 4.0
    s = og.Scene("checker_tiles", "coplanar neighbours of very different reflectance: an 8 x 8 checkerboard "
                 "floor (0.05 / 0.8) under a tiled ceiling with two emitter tiles.", "validation",
                 notes=["Room 4 x 2.7 x 4 m; 0.5 m tiles; floor tile (i, j) at x 0.5 i, z 0.5 j is light "
                        "when i + j is even; light tiles (i, j) = %s." % ", ".join("(%d, %d)" % t for t in LIGHT_TILES)])
    s.diffuse(dark=(0.05, 0.05, 0.05), light_tile=(0.80, 0.80, 0.80), wall=(0.60, 0.60, 0.60),
              ceiling=(0.75, 0.75, 0.75))
    s.emitter("light", (15.0, 15.0, 15.0))
    og.checkerboard(s, W, D, N, N, ("floor_light", "light_tile"), ("floor_dark", "dark"))
    for i, j, tile in og.floor_tiles(W, D, N, N, y=H, sign=-1):
        surface = "light" if (i, j) in LIGHT_TILES else "ceiling"
        s.add(surface, surface, tile)   # each surface of the material of its name
    og.closed_room(s, W, H, D, faces=og.WALLS, extra=("floor_light", "floor_dark", "ceiling", "light"))
    s.set_camera((2.0, 2.1, 3.9), (2.0, 0.0, 1.5), fov=68)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
