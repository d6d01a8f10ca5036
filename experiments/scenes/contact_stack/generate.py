#!/usr/bin/env python3
"""contact_stack (tuning): contact.

A closed room 4 x 2.7 x 3.5 m with boxes that touch the floor, the walls and each
other. Faces that lie on another polygon are omitted (bottoms on the floor, the
bottom of the stacked box, faces flush against a wall, the touching part of two
side-by-side boxes); the polygons they rest on stay whole, so every contact is a
concave corner whose radiance falls to zero at the contact line.

* base_*: 1.0 x 0.6 x 0.8 box on the floor; stack_* a 0.5 x 0.4 x 0.4 box on it,
  off-centre, covering part of base_top.
* wall_box_*: against the back wall (its back face omitted).
* corner_box_*: in the back-right corner (back and right faces omitted).
* tall_box_* and low_box_*: side by side, touching along x = 3.1 over their common
  depth; low_box_left is omitted and tall_box_right keeps only the strip above the
  low box.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D = 4.0, 2.7, 3.5
    s = og.Scene("contact_stack", "contact: boxes resting on the floor, stacked off-centre, flush against walls and "
                 "touching side by side (faces lying on another polygon omitted).", "tuning",
                 notes=["Room 4 x 2.7 x 3.5 m (back wall z = 0); one 0.6 x 0.6 m ceiling light."])
    s.diffuse(wall=(0.72, 0.72, 0.70), floor=(0.50, 0.47, 0.42), ceiling=(0.80, 0.80, 0.80),
              box_white=(0.75, 0.75, 0.72), box_red=(0.70, 0.20, 0.15), box_blue=(0.15, 0.25, 0.65),
              box_green=(0.20, 0.55, 0.25))
    s.emitter("light", (15.0, 14.0, 12.0))
    og.closed_room(s, W, H, D, insets=[og.inset("ceiling", x=(1.7, 2.3), z=(1.2, 1.8))])

    # a box on the floor and a smaller one stacked on it, off-centre (fully supported)
    s.add_faces("base", "box_white", og.box(0.9, 1.9, 0.0, 0.6, 1.4, 2.2, omit=("bottom",)))
    s.add_faces("stack", "box_red", og.box(1.3, 1.8, 0.6, 1.0, 1.5, 1.9, omit=("bottom",)))
    # flush against the back wall
    s.add_faces("wall_box", "box_blue", og.box(1.6, 2.4, 0.0, 0.9, 0.0, 0.5, omit=("bottom", "back")))
    # in the back-right corner, flush against two walls
    s.add_faces("corner_box", "box_green", og.box(3.5, 4.0, 0.0, 0.7, 0.0, 0.45, omit=("bottom", "back", "right")))
    # two boxes side by side touching along x = 3.1 (same depth z 1.2-1.7)
    tall = og.box(2.6, 3.1, 0.0, 0.6, 1.2, 1.7, omit=("bottom", "right"))
    s.add_faces("tall_box", "box_white", tall)
    # tall_box_right: only the part above the low box (y 0.35-0.6) is free
    s.add("tall_box_right", "box_white", og.aa_rect("x", 3.1, +1, {"y": (0.35, 0.6), "z": (1.2, 1.7)}))
    s.add_faces("low_box", "box_red", og.box(3.1, 3.55, 0.0, 0.35, 1.2, 1.7, omit=("bottom", "left")))
    s.set_camera((2.0, 2.0, 3.4), (2.2, 0.3, 1.1), fov=62)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
