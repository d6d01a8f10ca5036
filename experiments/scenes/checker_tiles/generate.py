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

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(HERE))
import objgen as og  # noqa: E402

NAME = "checker_tiles"
N = 8
LIGHT_TILES = [(2, 3), (5, 5)]  # (i along x, j along z)


def build():
    W, H, D = 4.0, 2.7, 4.0
    tx, tz = W / N, D / N
    s = og.Scene(NAME, "coplanar neighbours of very different reflectance: an 8 x 8 checkerboard floor "
                 "(0.05 / 0.8) under a tiled ceiling with two emitter tiles.", "validation",
                 notes=["Room 4 x 2.7 x 4 m; 0.5 m tiles; floor tile (i, j) at x 0.5 i, z 0.5 j is light "
                        "when i + j is even; light tiles (i, j) = %s." % ", ".join("(%d, %d)" % t for t in LIGHT_TILES)])
    s.material("dark", (0.05, 0.05, 0.05))
    s.material("light_tile", (0.80, 0.80, 0.80))
    s.material("wall", (0.60, 0.60, 0.60))
    s.material("ceiling", (0.75, 0.75, 0.75))
    s.material("light", (0.78, 0.78, 0.78), (15.0, 15.0, 15.0))
    for j in range(N):
        for i in range(N):
            rect = {"x": (i * tx, (i + 1) * tx), "z": (j * tz, (j + 1) * tz)}
            floor = og.aa_rect("y", 0.0, +1, rect)
            if (i + j) % 2 == 0:
                s.add("floor_light", "light_tile", floor)
            else:
                s.add("floor_dark", "dark", floor)
    for j in range(N):
        for i in range(N):
            rect = {"x": (i * tx, (i + 1) * tx), "z": (j * tz, (j + 1) * tz)}
            tile = og.aa_rect("y", H, -1, rect)
            if (i, j) in LIGHT_TILES:
                s.add("light", "light", tile)
            else:
                s.add("ceiling", "ceiling", tile)
    for face, axis, value, sign, ranges in [
        ("left_wall", "x", 0.0, +1, {"y": (0.0, H), "z": (0.0, D)}),
        ("right_wall", "x", W, -1, {"y": (0.0, H), "z": (0.0, D)}),
        ("back_wall", "z", 0.0, +1, {"x": (0.0, W), "y": (0.0, H)}),
        ("front_wall", "z", D, -1, {"x": (0.0, W), "y": (0.0, H)}),
    ]:
        s.add(face, "wall", og.aa_rect(axis, value, sign, ranges))
    s.shell("room", ["floor_light", "floor_dark", "ceiling", "light", "left_wall", "right_wall",
                     "back_wall", "front_wall"], W * H * D)
    s.floor_area = W * D
    s.set_camera((2.0, 2.1, 3.9), (2.0, 0.0, 1.5), fov=68)
    return s


def main():
    s = build()
    s.write(HERE)
    print(s.summary())


if __name__ == "__main__":
    main()
