#!/usr/bin/env python3
"""white_room (tuning): interreflection dominates.

A closed room 4 x 2.7 x 3.5 m whose surfaces reflect 0.7-0.85 (each wall a slightly
different tint), lit by one small 0.4 x 0.4 m ceiling emitter (1.1 % of the floor)
off the centre, with one box on the floor. Most of the light any surface receives
has bounced several times (mean reflectance ~0.8: about five bounces per path), so
truncating the iteration, or errors in the form factors, accumulate.
"""
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402


def build():
    W, H, D = 4.0, 2.7, 3.5
    s = og.Scene("white_room", "interreflection dominates: reflectances 0.7-0.85, a small emitter, one box.", "tuning",
                 notes=["Room 4 x 2.7 x 3.5 m; light 0.4 x 0.4 m at x 2.4-2.8, z 1.2-1.6; box 0.8 x 0.7 x 0.6 m."])
    s.diffuse(floor=(0.76, 0.73, 0.68), ceiling=(0.85, 0.85, 0.84))
    s.material("wall_left", (0.78, 0.82, 0.80), comment="a faint green")
    s.material("wall_right", (0.82, 0.78, 0.80), comment="a faint pink")
    s.material("wall_back", (0.82, 0.81, 0.76), comment="a faint yellow")
    s.material("wall_front", (0.76, 0.79, 0.83), comment="a faint blue")
    s.diffuse(box=(0.80, 0.80, 0.80))
    s.emitter("light", (20.0, 19.0, 17.0), kd=(0.80, 0.80, 0.80))
    mats = dict({wall: "wall_" + wall for wall in og.WALLS}, floor="floor", ceiling="ceiling")
    og.closed_room(s, W, H, D, insets=[og.inset("ceiling", x=(2.4, 2.8), z=(1.2, 1.6))], mats=mats)
    s.add_faces("box", "box", og.box(1.0, 1.8, 0.0, 0.7, 1.0, 1.6, omit=("bottom",)))
    s.set_camera((3.3, 1.7, 3.35), (1.5, 0.7, 0.8), fov=60)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
