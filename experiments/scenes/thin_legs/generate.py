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

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(HERE))
import objgen as og  # noqa: E402

NAME = "thin_legs"


def furniture(s, prefix, mat, leg_mat, *args):
    """A table-like piece (objgen.table_faces): surfaces prefix_top, _bottom, _edges, _legs."""
    f = og.table_faces(*args)
    s.add(prefix + "_top", mat, f["top"])
    s.add(prefix + "_bottom", mat, f["bottom"])
    s.add(prefix + "_edges", mat, f["edges"])
    s.add(prefix + "_legs", leg_mat, f["legs"])


def build():
    W, H, D = 4.0, 2.7, 3.5
    s = og.Scene(NAME, "thin occluders: a table with a 3 cm top on 4 x 4 cm legs, a stool with thin legs and "
                 "a 2 cm wall shelf under a ceiling emitter.", "validation",
                 notes=["Room 4 x 2.7 x 3.5 m; light x 1.8-2.4, z 1.2-1.8; table x 1.2-2.4, z 1.2-1.9; "
                        "stool x 2.8-3.15, z 2.0-2.35; shelf x 3.7-4.0, y 1.2-1.22, z 1.0-2.2."])
    s.material("wall", (0.70, 0.70, 0.68))
    s.material("floor", (0.60, 0.58, 0.55))
    s.material("ceiling", (0.80, 0.80, 0.80))
    s.material("wood", (0.60, 0.45, 0.30))
    s.material("metal", (0.35, 0.35, 0.38))
    s.material("shelf", (0.70, 0.70, 0.70))
    s.material("light", (0.78, 0.78, 0.78), (15.0, 14.5, 13.0))
    holes = og.room(s, W, H, D, {"floor": "floor", "ceiling": "ceiling", "walls": "wall"},
                    ceiling_holes=[{"x": (1.8, 2.4), "z": (1.2, 1.8)}])
    s.add("light", "light", holes["ceiling"])
    furniture(s, "table", "wood", "wood", 1.2, 2.4, 1.2, 1.9, 0.75, 0.03, 0.04, 0.05)
    furniture(s, "stool", "wood", "metal", 2.8, 3.15, 2.0, 2.35, 0.45, 0.03, 0.03, 0.02)
    shelf = og.box(3.7, 4.0, 1.2, 1.22, 1.0, 2.2, omit=("right",))
    s.add("shelf_top", "shelf", shelf.pop("top"))
    s.add("shelf_bottom", "shelf", shelf.pop("bottom"))
    s.add("shelf_edges", "shelf", list(shelf.values()))
    s.shell("room", ["floor", "ceiling", "left_wall", "right_wall", "back_wall", "front_wall", "light"], W * H * D)
    s.floor_area = W * D
    s.set_camera((1.6, 1.6, 3.4), (2.55, 0.7, 1.4), fov=70)
    return s


def main():
    s = build()
    s.write(HERE)
    print(s.summary())


if __name__ == "__main__":
    main()
