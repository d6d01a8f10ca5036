"""The units_m / units_mm twin: one small room, written in metres and in millimetres.

The geometry is defined in millimetres; the metre scene divides every coordinate
by 1000 and prints 6 decimals, the millimetre scene prints 3, so both files carry
the same digits. Reflectances and emitted radiances are the same (radiance does
not depend on the unit of length); areas, and so powers, differ by 10^6. A solver
whose tolerances, minimum areas or ray offsets are absolute lengths gives different
radiances for the two. Each twin's generate.py calls ``main`` with its units.
"""
import objgen as og

W, H, D = 3000.0, 2500.0, 3000.0       # mm
LIGHT = {"x": (1250.0, 1750.0), "z": (1250.0, 1750.0)}
BOX = dict(cx=1050.0, cz=1150.0, sx=600.0, sz=500.0, height=700.0, angle=30.0)
EYE, LOOK = (2600.0, 1700.0, 2900.0), (1150.0, 450.0, 1000.0)


def build(units):
    """The twin scene in `units`: "mm" (units_mm) or "m" (units_m)."""
    if units == "mm":
        name, k, unit, digits, label = "units_mm", 1.0, 1000.0, 3, "millimetres"
    elif units == "m":
        name, k, unit, digits, label = "units_m", 0.001, 1.0, 6, "metres"
    else:
        raise ValueError(units)
    twin = "units_m" if units == "mm" else "units_mm"
    s = og.Scene(name, "units: the same small room as %s, in %s (coordinates x %s); same Kd and Ke." % (
        twin, label, "1000" if units == "mm" else "1/1000"), "validation", units=label, unit=unit, digits=digits,
        notes=["Room 3 x 2.5 x 3 m; a 0.6 x 0.7 x 0.5 m box rotated 30 deg about y; a 0.5 x 0.5 m ceiling light."])
    s.diffuse(wall=(0.70, 0.70, 0.68), floor=(0.50, 0.47, 0.42), ceiling=(0.80, 0.80, 0.80), box=(0.65, 0.50, 0.35))
    s.emitter("light", (15.0, 14.0, 12.0))
    sc = lambda r: (r[0] * k, r[1] * k)
    og.closed_room(s, W * k, H * k, D * k, insets=[og.inset("ceiling", x=sc(LIGHT["x"]), z=sc(LIGHT["z"]))])
    b = BOX
    box = og.ybox(b["cx"], b["cz"], b["sx"], b["sz"], 0.0, b["height"], b["angle"])
    box = {f: [og.mul(v, k) for v in p] for f, p in box.items()}
    s.add_faces("box", "box", box)
    s.set_camera(og.mul(EYE, k), og.mul(LOOK, k), fov=60)
    return s


def main(units, script):
    """The units_m / units_mm generate.py's main: builds the scene in `units` ("m" or
    "mm"), writes it beside `script` (that generate.py's __file__), prints its summary."""
    og.generate(lambda: build(units), script)
