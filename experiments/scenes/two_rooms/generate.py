#!/usr/bin/env python3
"""two_rooms (validation): a room lit only indirectly.

Two rooms 4 x 2.7 x 3.5 m side by side along x, separated by a 15 cm wall
(x 4.0-4.15) with a doorway 0.9 m wide and 2.1 m high (z 2.2-3.1). The wall is
polygons around the opening on both sides, and the opening's reveal is four
polygons through the wall's thickness (door_threshold, door_lintel, door_jamb_near
at z = 2.2, door_jamb_far at z = 3.1); the two rooms and the reveal together are
one watertight shell. The only emitter is in room 1, flush in the dividing wall
and facing away from room 2 (-x): no point of room 2 sees any emitter point, so
everything in room 2 (surfaces room2_*) is lit by light that reflected in room 1
and came through the doorway.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D, T = 4.0, 2.7, 3.5, 0.15
    door = {"y": (0.0, 2.1), "z": (2.2, 3.1)}
    lamp = {"y": (1.2, 1.8), "z": (0.6, 1.4)}
    s = og.Scene("two_rooms", "a room lit only indirectly: two rooms joined by a doorway, the emitter in the first "
                 "facing away from the second.", "validation",
                 notes=["Room 1 x 0-4, room 2 x 4.15-8.15 (y 0-2.7, z 0-3.5); doorway z 2.2-3.1, height 2.1; "
                        "light on room 1's side of the dividing wall (x = 4.0) at y 1.2-1.8, z 0.6-1.4, facing -x."])
    s.diffuse(wall=(0.70, 0.70, 0.68), floor=(0.50, 0.47, 0.42), ceiling=(0.80, 0.80, 0.80), box=(0.70, 0.55, 0.40))
    s.emitter("light", (30.0, 28.5, 25.5))
    r1, r2 = og.room_names("room1_"), og.room_names("room2_")
    h1 = og.room(s, W, H, D, holes={"right": [door, lamp]}, names=r1)
    s.add("light", "light", h1["right"][1])          # h1["right"][0] is the doorway: left open
    og.room(s, W, H, D, holes={"left": [door]}, names=r2, x0=W + T)
    xr = (W, W + T)
    s.add("door_threshold", "floor", og.aa_rect("y", 0.0, +1, {"z": door["z"], "x": xr}))
    s.add("door_lintel", "wall", og.aa_rect("y", door["y"][1], -1, {"z": door["z"], "x": xr}))
    s.add("door_jamb_near", "wall", og.aa_rect("z", door["z"][0], +1, {"x": xr, "y": door["y"]}))
    s.add("door_jamb_far", "wall", og.aa_rect("z", door["z"][1], -1, {"x": xr, "y": door["y"]}))
    s.add_faces("room1_box", "box", og.box(1.0, 1.8, 0.0, 0.8, 1.5, 2.1, omit=("bottom",)))
    s.add_faces("room2_box", "box", og.box(6.0, 6.8, 0.0, 0.7, 1.2, 1.9, omit=("bottom",)))
    shell = list(r1.values()) + list(r2.values()) + ["light", "door_threshold", "door_lintel",
                                                      "door_jamb_near", "door_jamb_far"]
    s.shell("room", shell, 2 * W * H * D + T * 2.1 * 0.9)
    s.floor_area = W * D
    s.set_camera((7.9, 1.6, 0.3), (4.6, 0.9, 2.4), fov=62)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
