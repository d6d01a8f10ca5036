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

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(HERE))
import objgen as og  # noqa: E402

NAME = "gap_cabinet"


def build():
    W, H, D = 4.0, 2.7, 3.5
    s = og.Scene(NAME, "narrow gaps: a tall cabinet 5 cm from the back wall and 10 cm from the left wall; "
                 "its back and left faces see only interreflected light.", "tuning",
                 notes=["Room 4 x 2.7 x 3.5 m (back wall z = 0, left wall x = 0); cabinet x 0.10-0.70, z 0.05-0.55, "
                        "height 2.0; one 0.6 x 0.6 m ceiling light."])
    s.material("wall", (0.70, 0.69, 0.66))
    s.material("floor", (0.45, 0.40, 0.35))
    s.material("ceiling", (0.80, 0.80, 0.80))
    s.material("cabinet", (0.62, 0.48, 0.34), comment="light wood")
    s.material("light", (0.78, 0.78, 0.78), (16.0, 15.0, 13.0))
    lx, lz = (1.7, 2.3), (1.45, 2.05)
    holes = og.room(s, W, H, D, {"floor": "floor", "ceiling": "ceiling", "walls": "wall"},
                    ceiling_holes=[{"x": lx, "z": lz}])
    s.add("light", "light", holes["ceiling"])
    cab = og.box(0.10, 0.70, 0.0, 2.0, 0.05, 0.55, omit=("bottom",))
    s.add_faces("cabinet", "cabinet", cab)
    s.shell("room", ["floor", "ceiling", "left_wall", "right_wall", "back_wall", "front_wall", "light"], W * H * D)
    s.floor_area = W * D
    s.set_camera((1.5, 2.2, 3.35), (0.45, 1.05, 0.3), fov=55)
    return s


def main():
    s = build()
    s.write(HERE)
    print(s.summary())


if __name__ == "__main__":
    main()
