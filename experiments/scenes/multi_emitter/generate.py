#!/usr/bin/env python3
"""multi_emitter (tuning): several emitters of different colour, size and orientation.

A closed room 5 x 2.8 x 4 m with three emitters:

* light_ceiling: a large warm panel, 1.2 x 0.8 m, flush in the ceiling;
* light_wall: a small cool-blue panel, 0.5 x 0.45 m, flush in the back wall
  (vertical, facing +z);
* light_tilted: a green-ish 0.6 x 0.5 m panel tilted 30 degrees from horizontal,
  facing down and towards -x: the lower face of a 2 cm thin slab hung from the
  ceiling on a 3 cm square rod (the rod's faces end exactly on the slab's upper
  face, and its top on the ceiling).

Two boxes stand on the floor. Surfaces receive light of three colours from
three directions, so per-channel errors separate the emitters.
"""
import math
import os
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402

TILT = 30.0


def build():
    W, H, D = 5.0, 2.8, 4.0
    s = og.Scene("multi_emitter", "three emitters differing in colour, size and orientation "
                 "(ceiling, wall, tilted 30 deg).", "tuning",
                 notes=["Room 5 x 2.8 x 4 m; light_ceiling x 1.4-2.6, z 1.4-2.2; light_wall on the back wall "
                        "x 0.6-1.1, y 1.0-1.45; light_tilted centred at (3.9, 1.9, 1.8), normal (-0.5, -0.866, 0)."])
    s.diffuse(wall=(0.65, 0.65, 0.65), floor=(0.45, 0.45, 0.45), ceiling=(0.75, 0.75, 0.75), box=(0.70, 0.70, 0.70))
    s.material("panel", (0.40, 0.40, 0.40), comment="the tilted panel's back, edges and rod")
    s.emitter("light_warm", (9.0, 7.0, 4.5))
    s.emitter("light_blue", (4.0, 8.0, 20.0))
    s.emitter("light_green", (6.0, 14.0, 7.0))
    og.closed_room(s, W, H, D, insets=[og.inset("ceiling", "light_ceiling", "light_warm", x=(1.4, 2.6), z=(1.4, 2.2)),
                                       og.inset("back", "light_wall", "light_blue", x=(0.6, 1.1), y=(1.0, 1.45))])

    # the tilted panel: a thin oriented box whose -v face emits
    t = math.radians(TILT)
    v = (math.sin(t), math.cos(t), 0.0)        # the panel's back normal (up, towards +x)
    u = (math.cos(t), -math.sin(t), 0.0)
    w = (0.0, 0.0, 1.0)
    thick = 0.02
    face_c = (3.9, 1.9, 1.8)                   # centre of the emitting face
    c = og.add(face_c, og.mul(v, thick / 2))
    panel = og.oriented_box(c, u, v, w, 0.3, thick / 2, 0.25)
    s.add("light_tilted", "light_green", panel.pop("-v"))
    s.add("tilted_panel_back", "panel", panel.pop("+v"))
    s.add("tilted_panel_edges", "panel", list(panel.values()))
    # the rod: a 3 cm square from the ceiling down to the panel's back face
    back_c = og.add(face_c, og.mul(v, thick))
    r = 0.015

    def y_on_back(x):
        # the plane v . (p - back_c) = 0 solved for y (it does not depend on z)
        return back_c[1] - (v[0] / v[1]) * (x - back_c[0])

    xs, zs = (back_c[0] - r, back_c[0] + r), (back_c[2] - r, back_c[2] + r)
    bottom = {(x, z): (x, y_on_back(x), z) for x in xs for z in zs}
    top = {(x, z): (x, H, z) for x in xs for z in zs}
    rod = []
    for a, b, out in [((xs[0], zs[0]), (xs[0], zs[1]), (-1, 0, 0)), ((xs[1], zs[0]), (xs[1], zs[1]), (1, 0, 0)),
                      ((xs[0], zs[0]), (xs[1], zs[0]), (0, 0, -1)), ((xs[0], zs[1]), (xs[1], zs[1]), (0, 0, 1))]:
        rod.append(og.orient([bottom[a], bottom[b], top[b], top[a]], out))
    s.add("rod", "panel", rod)

    s.add_faces("box_low", "box", og.box(1.0, 1.8, 0.0, 0.5, 2.0, 2.6, omit=("bottom",)))
    s.add_faces("box_tall", "box", og.box(2.8, 3.3, 0.0, 1.2, 0.8, 1.3, omit=("bottom",)))
    s.set_camera((1.9, 1.5, 3.9), (2.9, 1.1, 0.6), fov=72)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
