"""objgen: a small OBJ + MTL writer for the radiosity test scenes (Python 3, standard library).

A scene is a list of surfaces; a surface has a name, one material and a list of
polygons, each a list of (x, y, z) vertices. ``Scene.write(folder)`` writes
``<name>.obj`` and ``<name>.mtl`` in the format ``src/scene/obj.rs`` reads: one
``o NAME`` + ``g NAME`` block per surface, ``usemtl``, ``v`` and ``f`` lines, a
``# Camera: ...`` comment, and in the MTL ``Kd`` (diffuse reflectance), ``Ke``
(emitted radiance, one-sided, along the normal), ``Ka 0 0 0``, ``Ks 0 0 0``,
``illum 1``.

Conventions (the project's): y is up, right-handed; every polygon is planar and
convex, counter-clockwise seen from the lit side, so that
normalize((v1-v0) x (v2-v0)) points into the room (walls) or out of a solid.

Before anything is written the scene is checked, on the coordinates exactly as
printed (``%.6f``): every polygon planar (1e-5 of its longest edge; the loader allows 1e-4) and strictly
convex with no collinear vertices, no two coplanar polygons overlapping, no edge
piercing another polygon's interior (solids do not interpenetrate), each
declared shell (a room) watertight (every edge matched by an opposite edge, with
T-junctions split) and wound inwards (its enclosed volume), every material
within 0 <= Kd <= 0.85, every emitter at least 1 % of the floor's area. Any
failure raises ``SceneError``: a generator never writes a broken file.

Helpers: ``aa_rect`` / ``aa_tiling`` (axis-aligned rectangles, subdivided into
tiles with holes that other surfaces fill), ``box`` (axis-aligned box faces,
some omitted), ``ybox`` (a box rotated about the y axis), ``oriented_box`` (any
orthonormal frame), ``prism`` (a regular n-gon prism), ``triangulate_quads``,
``table_faces``, ``leaning_slab``. Rooms: ``room`` (the six inward faces, with holes),
``closed_room`` (a room with emitters or other surfaces flush in its holes, declared
as the scene's watertight shell), ``floor_tiles`` / ``checkerboard`` (tiled floors).
``generate`` is every generate.py's main: build, write beside the script, summarise.
"""

import math
import os

class SceneError(Exception):
    pass


# ----------------------------------------------------------------------------------------
# vector helpers
# ----------------------------------------------------------------------------------------

def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def newell(poly):
    """Twice the vector area of a polygon (Newell's method)."""
    nx = ny = nz = 0.0
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        nx += (a[1] - b[1]) * (a[2] + b[2])
        ny += (a[2] - b[2]) * (a[0] + b[0])
        nz += (a[0] - b[0]) * (a[1] + b[1])
    return (nx, ny, nz)


def area(poly):
    return 0.5 * norm(newell(poly))


def normal(poly):
    return unit(newell(poly))


def centroid(poly):
    s = (0.0, 0.0, 0.0)
    for p in poly:
        s = add(s, p)
    return mul(s, 1.0 / len(poly))


def orient(poly, want):
    """The polygon, reversed if its normal points away from `want`."""
    return list(poly) if dot(newell(poly), want) > 0 else list(reversed(poly))


def fmt(x, digits=6):
    s = "%.*f" % (digits, x)
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return s


def rounded(p, digits=6):
    return tuple(float(fmt(c, digits)) for c in p)


def fmt_short(x):
    """A camera number: up to 4 decimals, no trailing zeros."""
    s = ("%.4f" % x).rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


# ----------------------------------------------------------------------------------------
# primitives
# ----------------------------------------------------------------------------------------

_CYCLIC = {"x": ("y", "z"), "y": ("z", "x"), "z": ("x", "y")}
_IDX = {"x": 0, "y": 1, "z": 2}


def _point(axis, value, a_axis, a, b_axis, b):
    p = [0.0, 0.0, 0.0]
    p[_IDX[axis]] = value
    p[_IDX[a_axis]] = a
    p[_IDX[b_axis]] = b
    return tuple(p)


def aa_rect(axis, value, sign, ranges):
    """An axis-aligned rectangle in the plane `axis` = `value`, normal `sign` * e_axis.
    `ranges` maps the two other axis names to (lo, hi)."""
    a_axis, b_axis = _CYCLIC[axis]
    a0, a1 = ranges[a_axis]
    b0, b1 = ranges[b_axis]
    if not (a1 > a0 and b1 > b0):
        raise SceneError("empty rectangle %r" % (ranges,))
    P = lambda a, b: _point(axis, value, a_axis, a, b_axis, b)
    if sign > 0:
        return [P(a0, b0), P(a1, b0), P(a1, b1), P(a0, b1)]
    return [P(a0, b0), P(a0, b1), P(a1, b1), P(a1, b0)]


def _linspace(lo, hi, n):
    return [lo + (hi - lo) * i / n for i in range(n + 1)]


def aa_tiling(axis, value, sign, ranges, holes=(), tiles=None, merge=True):
    """Tiles an axis-aligned rectangle exactly (shared edges, no overlap, no gap).

    `holes`: list of range dicts (each inside `ranges`); every hole becomes exactly
    one rectangle, returned separately so another surface (an emitter, a doorway,
    nothing) can fill it. `tiles`: optional dict axis -> n, a uniform subdivision.
    With `merge`, consecutive non-hole cells along the first in-plane axis are
    merged into one rectangle. Returns (rest_polys, hole_polys)."""
    a_axis, b_axis = _CYCLIC[axis]
    cuts = {}
    for ax in (a_axis, b_axis):
        lo, hi = ranges[ax]
        pts = set([lo, hi])
        if tiles and ax in tiles:
            pts.update(_linspace(lo, hi, tiles[ax]))
        for h in holes:
            h0, h1 = h[ax]
            if not (lo <= h0 < h1 <= hi):
                raise SceneError("hole %r outside %r" % (h, ranges))
            pts.update([h0, h1])
        merged = []
        for q in sorted(round(q, 9) for q in pts):
            if not merged or q - merged[-1] > 1e-9:
                merged.append(q)
        cuts[ax] = merged

    def hole_of(a0, a1, b0, b1):
        for k, h in enumerate(holes):
            if h[a_axis][0] <= a0 and a1 <= h[a_axis][1] and h[b_axis][0] <= b0 and b1 <= h[b_axis][1]:
                return k
        return None

    rest = []
    hole_cells = [[] for _ in holes]
    A, B = cuts[a_axis], cuts[b_axis]
    for j in range(len(B) - 1):
        b0, b1 = B[j], B[j + 1]
        run = None
        for i in range(len(A) - 1):
            a0, a1 = A[i], A[i + 1]
            k = hole_of(a0, a1, b0, b1)
            if k is not None:
                hole_cells[k].append((a0, a1, b0, b1))
                if run is not None:
                    rest.append(run)
                    run = None
                continue
            if merge and run is not None:
                run = (run[0], a1, b0, b1)
            else:
                if run is not None:
                    rest.append(run)
                run = (a0, a1, b0, b1)
        if run is not None:
            rest.append(run)
    polys = [aa_rect(axis, value, sign, {a_axis: (c[0], c[1]), b_axis: (c[2], c[3])}) for c in rest]
    hole_polys = []
    for h in holes:
        hole_polys.append(aa_rect(axis, value, sign, {a_axis: h[a_axis], b_axis: h[b_axis]}))
    # a hole covering several cells is still returned as one rectangle
    return polys, hole_polys


def triangulate_quads(polys):
    """Each quad split into two triangles along its v0-v2 diagonal."""
    out = []
    for p in polys:
        if len(p) == 3:
            out.append(p)
        else:
            for k in range(1, len(p) - 1):
                out.append([p[0], p[k], p[k + 1]])
    return out


def _closed_volume(polys):
    """Signed volume enclosed by outward-wound polygons (divergence theorem)."""
    v = 0.0
    for p in polys:
        v += dot(p[0], newell(p)) / 2.0
    return v / 3.0


FACE_NAMES = {"+u": "right", "-u": "left", "+v": "top", "-v": "bottom", "+w": "front", "-w": "back"}


def oriented_box(center, u, v, w, hu, hv, hw, omit=(), names=None):
    """A box with orthonormal right-handed axes u, v, w (u x v = w) and half extents.
    Returns {face: polygon} with outward normals; faces '+u' '-u' '+v' '-v' '+w' '-w'
    (or the names `names` maps them to); `omit` lists faces to leave out."""
    c = center
    if norm(sub(cross(u, v), w)) > 1e-9:
        raise SceneError("oriented_box axes are not right-handed orthonormal")

    def P(su, sv, sw):
        return add(add(add(c, mul(u, su * hu)), mul(v, sv * hv)), mul(w, sw * hw))

    faces = {
        "+u": [P(1, -1, -1), P(1, 1, -1), P(1, 1, 1), P(1, -1, 1)],
        "-u": [P(-1, -1, -1), P(-1, -1, 1), P(-1, 1, 1), P(-1, 1, -1)],
        "+v": [P(-1, 1, -1), P(-1, 1, 1), P(1, 1, 1), P(1, 1, -1)],
        "-v": [P(-1, -1, -1), P(1, -1, -1), P(1, -1, 1), P(-1, -1, 1)],
        "+w": [P(-1, -1, 1), P(1, -1, 1), P(1, 1, 1), P(-1, 1, 1)],
        "-w": [P(-1, -1, -1), P(-1, 1, -1), P(1, 1, -1), P(1, -1, -1)],
    }
    vol = _closed_volume(list(faces.values()))
    if abs(vol - 8 * hu * hv * hw) > 1e-9 * max(1.0, vol):
        raise SceneError("oriented_box winding is wrong (volume %g)" % vol)
    names = names or {}
    out = {}
    for k, poly in faces.items():
        name = names.get(k, k)
        if name in omit or k in omit:
            continue
        out[name] = poly
    return out


def box(x0, x1, y0, y1, z0, z1, omit=()):
    """Axis-aligned box faces with outward normals: 'left' (-x), 'right' (+x),
    'bottom' (-y), 'top' (+y), 'back' (-z), 'front' (+z); `omit` lists faces to drop."""
    if not (x1 > x0 and y1 > y0 and z1 > z0):
        raise SceneError("empty box")
    faces = {
        "left": aa_rect("x", x0, -1, {"y": (y0, y1), "z": (z0, z1)}),
        "right": aa_rect("x", x1, +1, {"y": (y0, y1), "z": (z0, z1)}),
        "bottom": aa_rect("y", y0, -1, {"z": (z0, z1), "x": (x0, x1)}),
        "top": aa_rect("y", y1, +1, {"z": (z0, z1), "x": (x0, x1)}),
        "back": aa_rect("z", z0, -1, {"x": (x0, x1), "y": (y0, y1)}),
        "front": aa_rect("z", z1, +1, {"x": (x0, x1), "y": (y0, y1)}),
    }
    vol = _closed_volume(list(faces.values()))
    if abs(vol - (x1 - x0) * (y1 - y0) * (z1 - z0)) > 1e-9 * max(1.0, vol):
        raise SceneError("box winding is wrong")
    for k in omit:
        if k not in faces:
            raise SceneError("unknown face %r" % k)
    return {k: p for k, p in faces.items() if k not in omit}


def ybox(cx, cz, sx, sz, y0, y1, angle_deg, omit=("bottom",)):
    """A box of size sx (along its local x) by sz (local z), from y0 to y1, centred at
    (cx, cz) and rotated by angle_deg about the y axis (positive: x turns towards -z).
    Faces named as in `box` (local axes); the bottom is omitted by default."""
    t = math.radians(angle_deg)
    u = (math.cos(t), 0.0, -math.sin(t))
    v = (0.0, 1.0, 0.0)
    w = (math.sin(t), 0.0, math.cos(t))
    c = (cx, 0.5 * (y0 + y1), cz)
    return oriented_box(c, u, v, w, sx / 2.0, (y1 - y0) / 2.0, sz / 2.0, omit=omit, names=FACE_NAMES)


def prism(cx, cz, r, n, y0, y1, phase_deg=0.0, omit=("bottom",)):
    """A regular n-gon prism (circumradius r) about the vertical axis through (cx, cz).
    Returns {'top': n-gon, 'bottom': n-gon, 'sides': [quads]} with outward normals."""
    pts = []
    for k in range(n):
        a = math.radians(phase_deg) + 2.0 * math.pi * k / n
        pts.append((cx + r * math.cos(a), cz + r * math.sin(a)))
    top = orient([(x, y1, z) for x, z in pts], (0, 1, 0))
    bottom = orient([(x, y0, z) for x, z in pts], (0, -1, 0))
    sides = []
    for k in range(n):
        (xa, za), (xb, zb) = pts[k], pts[(k + 1) % n]
        quad = [(xa, y0, za), (xb, y0, zb), (xb, y1, zb), (xa, y1, za)]
        mid = (0.5 * (xa + xb) - cx, 0.0, 0.5 * (za + zb) - cz)
        sides.append(orient(quad, mid))
    out = {"top": top, "bottom": bottom, "sides": sides}
    for k in omit:
        del out[k]
    return out


# ----------------------------------------------------------------------------------------
# the scene
# ----------------------------------------------------------------------------------------

EMITTER_KD = (0.78, 0.78, 0.78)   # the usual reflectance of an emitter's surface


class Scene:
    def __init__(self, name, failure, half, units="metres", unit=1.0, notes=(), digits=6):
        """`unit`: the length of one metre in scene units (1000 for millimetres); the
        checks' tolerances scale with it. `digits`: decimals written (6 in metres:
        micrometres; 3 in millimetres gives the same digits)."""
        self.digits = digits
        self.name = name
        self.failure = failure
        self.half = half
        self.units = units
        self.unit = unit
        self.notes = list(notes)
        self.materials = {}   # name -> (kd, ke, comment)
        self.surfaces = []    # [name, material, [polys]]
        self._by_name = {}
        self.camera = None
        self.shells = []      # (label, [surface names], expected volume or None)
        self.floor_area = None

    # -- building --

    def material(self, name, kd, ke=(0.0, 0.0, 0.0), comment=None):
        if name in self.materials:
            raise SceneError("material %s defined twice" % name)
        self.materials[name] = (tuple(kd), tuple(ke), comment)
        return name

    def diffuse(self, **kds):
        """Defines several non-emitting materials at once, name=Kd, in the order given."""
        for name, kd in kds.items():
            self.material(name, kd)

    def emitter(self, name, ke, kd=EMITTER_KD, comment=None):
        """Defines an emitting material: radiance `ke`, reflectance `kd`."""
        return self.material(name, kd, ke, comment)

    def add(self, surface, material, polys):
        """Adds polygons (a polygon, or a list of polygons) to a surface."""
        if polys and isinstance(polys[0][0], (int, float)):
            polys = [polys]
        if surface in self._by_name:
            s = self._by_name[surface]
            if s[1] != material:
                raise SceneError("surface %s: one material per surface (%s, %s)" % (surface, s[1], material))
        else:
            s = [surface, material, []]
            self.surfaces.append(s)
            self._by_name[surface] = s
        for p in polys:
            s[2].append([tuple(float(c) for c in v) for v in p])

    def add_faces(self, prefix, material, faces, group=None):
        """Adds a dict of faces (from box, ybox, oriented_box, prism): each face its own
        surface `prefix_face`, or, where `group` maps a face name to a surface name, that."""
        for k, p in faces.items():
            name = (group or {}).get(k, "%s_%s" % (prefix, k) if prefix else k)
            polys = p if k == "sides" else [p]
            self.add(name, material, polys)

    def add_parts(self, prefix, material, faces, *own, rest="edges"):
        """Adds the faces named in `own` each as its own surface `prefix_face`, in that
        order, then all the other faces together as the surface `prefix_rest`."""
        faces = dict(faces)
        for k in own:
            self.add("%s_%s" % (prefix, k), material, faces.pop(k))
        self.add("%s_%s" % (prefix, rest), material, list(faces.values()))

    def add_table(self, prefix, material, leg_material, table):
        """Adds a table (from table_faces) as the surfaces prefix_top, prefix_bottom,
        prefix_edges and prefix_legs (the legs of `leg_material`)."""
        self.add(prefix + "_top", material, table["top"])
        self.add(prefix + "_bottom", material, table["bottom"])
        self.add(prefix + "_edges", material, table["edges"])
        self.add(prefix + "_legs", leg_material, table["legs"])

    def set_camera(self, eye, look_at, up=(0.0, 1.0, 0.0), fov=55.0):
        self.camera = (tuple(eye), tuple(look_at), tuple(up), float(fov))

    def shell(self, label, surfaces, volume=None):
        """Declares that the named surfaces together close a room (watertight,
        wound inwards), of the given volume if known."""
        self.shells.append((label, list(surfaces), volume))

    def room_shell(self, W, H, D, surfaces):
        """Declares the W x H x D room closed by `surfaces` (the shell "room", of volume
        W H D) and its floor area W D, against which the emitters' sizes are checked."""
        self.shell("room", surfaces, W * H * D)
        self.floor_area = W * D

    # -- counting --

    def polygon_count(self):
        return sum(len(s[2]) for s in self.surfaces)

    def patch_count(self):
        """Patches after the loader: quads and triangles stay, n-gons are fanned."""
        return sum(1 if len(p) <= 4 else len(p) - 2 for s in self.surfaces for p in s[2])

    def emitters(self):
        return [s for s in self.surfaces if max(self.materials[s[1]][1]) > 0]

    # -- checks --

    def _rounded_surfaces(self):
        return [(s[0], s[1], [[rounded(v, self.digits) for v in p] for p in s[2]]) for s in self.surfaces]

    def check(self):
        surfs = self._rounded_surfaces()
        if self.camera is None:
            raise SceneError("no camera")
        for name, (kd, ke, _) in self.materials.items():
            if len(kd) != 3 or len(ke) != 3:
                raise SceneError("material %s: need three channels" % name)
            if not all(0.0 <= c <= 0.85 for c in kd):
                raise SceneError("material %s: Kd %r outside [0, 0.85]" % (name, kd))
            if not all(c >= 0.0 for c in ke):
                raise SceneError("material %s: Ke < 0" % name)
        used = set(s[1] for s in surfs)
        for m in used:
            if m not in self.materials:
                raise SceneError("material %s used but not defined" % m)
        for m in self.materials:
            if m not in used:
                raise SceneError("material %s defined but not used" % m)
        polys = []  # (surface index, polygon)
        for si, (name, _, ps) in enumerate(surfs):
            if not ps:
                raise SceneError("surface %s is empty" % name)
            for p in ps:
                self._check_polygon(name, p)
                polys.append((si, p))
        self._check_overlaps(surfs, polys)
        self._check_piercing(surfs, polys)
        for label, names, volume in self.shells:
            self._check_shell(label, names, volume, surfs)
        if not self.emitters():
            raise SceneError("no emitter")
        if self.floor_area:
            for s in self.emitters():
                for p in s[2]:
                    a = area(p)
                    if a < 0.01 * self.floor_area * (1 - 1e-9):
                        raise SceneError("emitter %s: a polygon of area %g < 1 %% of the floor's %g" % (
                            s[0], a, self.floor_area))

    def _check_polygon(self, name, p):
        u = self.unit
        n = len(p)
        if n < 3:
            raise SceneError("%s: polygon with %d vertices" % (name, n))
        N = newell(p)
        A2 = norm(N)
        longest = max(norm(sub(p[(i + 1) % n], p[i])) for i in range(n))
        if A2 <= 1e-12 * u * u:
            raise SceneError("%s: zero-area polygon %r" % (name, p))
        nn = mul(N, 1.0 / A2)
        c = centroid(p)
        dev = max(abs(dot(sub(q, c), nn)) for q in p)
        if dev > 1e-5 * longest:
            raise SceneError("%s: polygon not planar (deviation %g, longest edge %g)" % (name, dev, longest))
        for i in range(n):
            a, b, cc = p[i - 1], p[i], p[(i + 1) % n]
            turn = dot(cross(sub(b, a), sub(cc, b)), nn)
            if turn <= 1e-6 * longest * longest:
                raise SceneError("%s: polygon not strictly convex at vertex %d: %r" % (name, i, p))

    @staticmethod
    def _plane(p):
        n = normal(p)
        # canonical direction: the largest component positive
        k = max(range(3), key=lambda i: abs(n[i]))
        if n[k] < 0:
            n = mul(n, -1.0)
        return n, dot(n, centroid(p))

    def _check_overlaps(self, surfs, polys):
        u = self.unit
        buckets = {}
        for idx, (si, p) in enumerate(polys):
            n, d = self._plane(p)
            key = (round(n[0], 4), round(n[1], 4), round(n[2], 4), round(d / u, 4))
            buckets.setdefault(key, []).append(idx)
        for key, members in buckets.items():
            if len(members) < 2:
                continue
            n = key[:3]
            k = max(range(3), key=lambda i: abs(n[i]))
            ax = [i for i in range(3) if i != k]
            proj = []
            for idx in members:
                q = [(v[ax[0]], v[ax[1]]) for v in polys[idx][1]]
                if _area2(q) < 0:
                    q = q[::-1]
                proj.append((idx, q, _bbox2(q)))
            for i in range(len(proj)):
                for j in range(i + 1, len(proj)):
                    ia, qa, ba = proj[i]
                    ib, qb, bb = proj[j]
                    if ba[0] >= bb[2] or bb[0] >= ba[2] or ba[1] >= bb[3] or bb[1] >= ba[3]:
                        continue
                    inter = _clip(qa, qb)
                    if inter and _area2(inter) / 2 > 1e-9 * u * u:
                        raise SceneError("coplanar polygons overlap: %s %r and %s %r (overlap area %g)" % (
                            surfs[polys[ia][0]][0], polys[ia][1], surfs[polys[ib][0]][0], polys[ib][1],
                            _area2(inter) / 2))

    def _check_piercing(self, surfs, polys):
        """No polygon edge crosses another polygon's plane at a point strictly inside it."""
        u = self.unit
        eps = 1e-6 * u
        cell = 0.25 * u
        grid = {}
        info = []
        for idx, (si, p) in enumerate(polys):
            lo = [min(v[i] for v in p) for i in range(3)]
            hi = [max(v[i] for v in p) for i in range(3)]
            n = normal(p)
            d = dot(n, p[0])
            # in-plane edge normals (pointing inwards) for the point-in-polygon test
            edges = []
            m = len(p)
            for i in range(m):
                a, b = p[i], p[(i + 1) % m]
                e = unit(sub(b, a))
                inward = cross(n, e)
                edges.append((a, inward))
            info.append((lo, hi, n, d, edges))
            for key in _cells(lo, hi, cell):
                grid.setdefault(key, []).append(idx)
        for idx, (si, p) in enumerate(polys):
            m = len(p)
            for i in range(m):
                a, b = p[i], p[(i + 1) % m]
                lo = [min(a[k], b[k]) for k in range(3)]
                hi = [max(a[k], b[k]) for k in range(3)]
                cands = set()
                for key in _cells(lo, hi, cell):
                    cands.update(grid.get(key, ()))
                cands.discard(idx)
                for j in cands:
                    plo, phi, n, d, edges = info[j]
                    if any(hi[k] < plo[k] - eps or lo[k] > phi[k] + eps for k in range(3)):
                        continue
                    da = dot(n, a) - d
                    db = dot(n, b) - d
                    if not ((da > eps and db < -eps) or (da < -eps and db > eps)):
                        continue
                    t = da / (da - db)
                    x = add(a, mul(sub(b, a), t))
                    if all(dot(sub(x, e0), inw) > eps for e0, inw in edges):
                        raise SceneError("an edge of %s %r pierces %s %r at %r" % (
                            surfs[si][0], p, surfs[polys[j][0]][0], polys[j][1], x))

    def _check_shell(self, label, names, volume, surfs):
        u = self.unit
        eps = 1e-6 * u
        chosen = [s for s in surfs if s[0] in names]
        missing = set(names) - set(s[0] for s in chosen)
        if missing:
            raise SceneError("shell %s: unknown surfaces %r" % (label, sorted(missing)))
        polys = [p for s in chosen for p in s[2]]
        verts = sorted(set(v for p in polys for v in p))
        segs = {}
        for p in polys:
            m = len(p)
            for i in range(m):
                a, b = p[i], p[(i + 1) % m]
                ab = sub(b, a)
                L2 = dot(ab, ab)
                L = math.sqrt(L2)
                ts = [0.0, 1.0]
                lo = [min(a[k], b[k]) - eps for k in range(3)]
                hi = [max(a[k], b[k]) + eps for k in range(3)]
                for v in verts:
                    if any(v[k] < lo[k] or v[k] > hi[k] for k in range(3)):
                        continue
                    av = sub(v, a)
                    t = dot(av, ab) / L2
                    if t <= 1e-9 or t >= 1 - 1e-9:
                        continue
                    if norm(cross(av, ab)) / L <= eps:
                        ts.append(t)
                ts.sort()
                pts = [add(a, mul(ab, t)) for t in ts]
                for k in range(len(pts) - 1):
                    key = (_key(pts[k], eps), _key(pts[k + 1], eps))
                    if key[0] == key[1]:
                        continue
                    segs[key] = segs.get(key, 0) + 1
        bad = []
        for (pa, pb), cnt in segs.items():
            if segs.get((pb, pa), 0) != cnt:
                bad.append((pa, pb, cnt, segs.get((pb, pa), 0)))
        if bad:
            raise SceneError("shell %s is not closed: %d unmatched edge pieces, e.g. %r" % (label, len(bad), bad[:4]))
        vol = -_closed_volume(polys)
        if vol <= 0:
            raise SceneError("shell %s is wound outwards (volume %g)" % (label, vol))
        if volume is not None and abs(vol - volume) > 1e-6 * volume:
            raise SceneError("shell %s encloses %g, expected %g" % (label, vol, volume))
        if label == "room" or len(self.shells) == 1:
            e = self.camera[0]
            inside = all(min(v[k] for v in verts) < e[k] < max(v[k] for v in verts) for k in range(3))
            if not inside:
                raise SceneError("camera eye %r is outside the room" % (e,))

    # -- writing --

    def write(self, folder):
        self.check()
        os.makedirs(folder, exist_ok=True)
        obj_path = os.path.join(folder, self.name + ".obj")
        mtl_path = os.path.join(folder, self.name + ".mtl")
        eye, look, up, fov = self.camera
        trip = lambda v: "(%s)" % ", ".join(fmt_short(c) for c in v)
        lines = [
            "# %s: %s" % (self.name, self.failure),
            "# Half: %s. Units: %s. %d polygons in %d surfaces." % (
                self.half, self.units, self.polygon_count(), len(self.surfaces)),
            "# Written by generate.py beside this file (python3 experiments/scenes/%s/generate.py); do not edit by hand." % self.name,
            "# Winding: counter-clockwise seen from the lit side; normal = normalize((v1-v0) x (v2-v0))",
            "# points into the room, or out of a solid. Every polygon is planar and convex; no two overlap.",
        ]
        lines += ["# " + n for n in self.notes]
        lines += [
            "# Camera: eye %s, look-at %s, up %s, vertical fov %s deg." % (trip(eye), trip(look), trip(up), fmt_short(fov)),
            "# Materials: %s.mtl (Kd = diffuse reflectance, Ke = emitted radiance, linear RGB)." % self.name,
            "mtllib %s.mtl" % self.name,
        ]
        nv = 0
        for name, mat, polys in self.surfaces:
            lines += ["", "o " + name, "g " + name, "usemtl " + mat]
            for p in polys:
                for v in p:
                    d = self.digits
                    lines.append("v %s %s %s" % (fmt(v[0], d), fmt(v[1], d), fmt(v[2], d)))
                lines.append("f " + " ".join(str(nv + 1 + k) for k in range(len(p))))
                nv += len(p)
        with open(obj_path, "w", newline="\n") as f:
            f.write("\n".join(lines) + "\n")
        ml = [
            "# %s materials, all Lambertian. Kd: diffuse reflectance; Ke: emitted radiance" % self.name,
            "# (one-sided, along the face normal). Linear RGB. Written by generate.py; do not edit by hand.",
        ]
        for name, (kd, ke, comment) in self.materials.items():
            ml += [""]
            if comment:
                ml.append("# " + comment)
            ml += [
                "newmtl " + name,
                "Kd %s" % " ".join(_num(c) for c in kd),
                "Ka 0 0 0",
                "Ks 0 0 0",
                "Ke %s" % " ".join(_num(c) for c in ke),
                "illum 1",
            ]
        with open(mtl_path, "w", newline="\n") as f:
            f.write("\n".join(ml) + "\n")
        return obj_path

    def summary(self):
        em = ", ".join("%s %.3g" % (s[0], sum(area(p) for p in s[2]) / self.unit ** 2) for s in self.emitters())
        return "%-14s %-10s %5d polygons %5d patches %3d surfaces; emitters (m2): %s" % (
            self.name, self.half, self.polygon_count(), self.patch_count(), len(self.surfaces), em)


def _num(c):
    s = ("%.4f" % c).rstrip("0").rstrip(".")
    return "0" if s in ("", "-0") else s


def _key(p, eps):
    q = 10.0 * eps
    return (round(p[0] / q), round(p[1] / q), round(p[2] / q))


def _cells(lo, hi, h):
    r = [range(int(math.floor(lo[k] / h)), int(math.floor(hi[k] / h)) + 1) for k in range(3)]
    for i in r[0]:
        for j in r[1]:
            for k in r[2]:
                yield (i, j, k)


def _area2(q):
    s = 0.0
    for i in range(len(q)):
        a, b = q[i], q[(i + 1) % len(q)]
        s += a[0] * b[1] - b[0] * a[1]
    return s


def _bbox2(q):
    return (min(p[0] for p in q), min(p[1] for p in q), max(p[0] for p in q), max(p[1] for p in q))


def _clip(subject, clip):
    """Sutherland-Hodgman: subject polygon clipped by a convex CCW polygon."""
    out = subject
    n = len(clip)
    for i in range(n):
        a, b = clip[i], clip[(i + 1) % n]
        inp, out = out, []
        if not inp:
            break
        side = lambda p: (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        for k in range(len(inp)):
            p, q = inp[k], inp[(k + 1) % len(inp)]
            sp, sq = side(p), side(q)
            if sp >= 0:
                out.append(p)
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                out.append((p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t))
    return out


# ----------------------------------------------------------------------------------------
# rooms, and a generate.py's main
# ----------------------------------------------------------------------------------------

ROOM_FACES = ("floor", "ceiling", "left", "right", "back", "front")
WALLS = ("left", "right", "back", "front")
ROOM_NAMES = {"floor": "floor", "ceiling": "ceiling", "left": "left_wall", "right": "right_wall",
              "back": "back_wall", "front": "front_wall"}
ROOM_MATERIALS = {"floor": "floor", "ceiling": "ceiling", "walls": "wall"}


def room_names(prefix):
    """The surface names of a room's faces, each prefixed (room1_floor, room1_left_wall...)."""
    return {face: prefix + name for face, name in ROOM_NAMES.items()}


def room_face(W, H, D, face, x0=0.0, z0=0.0):
    """(axis, value, sign, ranges) of one inward face of the room `room` builds."""
    x1, z1 = x0 + W, z0 + D
    return {
        "floor": ("y", 0.0, +1, {"z": (z0, z1), "x": (x0, x1)}),
        "ceiling": ("y", H, -1, {"z": (z0, z1), "x": (x0, x1)}),
        "left": ("x", x0, +1, {"y": (0.0, H), "z": (z0, z1)}),
        "right": ("x", x1, -1, {"y": (0.0, H), "z": (z0, z1)}),
        "back": ("z", z0, +1, {"x": (x0, x1), "y": (0.0, H)}),
        "front": ("z", z1, -1, {"x": (x0, x1), "y": (0.0, H)}),
    }[face]


def room(scene, W, H, D, mats=ROOM_MATERIALS, holes=None, names=None, x0=0.0, z0=0.0, custom=None,
         unmerged=(), faces=ROOM_FACES):
    """The inward faces of the room [x0, x0+W] x [0, H] x [z0, z0+D]: floor, ceiling,
    left (x = x0), right, back (z = z0), front; only those in `faces`. `mats` maps each
    of these to a material (or 'walls'). `holes[face]`: rectangles (range dicts) left
    for other surfaces; returns {face: [hole polygons]}. Surfaces are named by `names`
    (default ROOM_NAMES: floor, ceiling, left_wall, right_wall, back_wall, front_wall).
    `custom` maps a face to its own list of polygons, which replace the plain rectangle
    (e.g. triangles). Faces in `unmerged` keep every grid cell around their holes as its
    own rectangle."""
    names = names or {}
    holes = holes or {}
    holes_out = {}
    for face in faces:
        axis, value, sign, ranges = room_face(W, H, D, face, x0, z0)
        rest, hp = aa_tiling(axis, value, sign, ranges, holes=holes.get(face, ()), merge=face not in unmerged)
        if custom and face in custom:
            rest = custom[face]
        holes_out[face] = hp
        if rest:
            scene.add(names.get(face, ROOM_NAMES[face]), mats.get(face, mats.get("walls")), rest)
    return holes_out


def inset(face, surface="light", material="light", **ranges):
    """A surface flush in a hole of one face of a closed_room: `ranges` the hole's
    rectangle (e.g. x=(1.7, 2.3), z=(1.2, 1.8) in the ceiling); by default the emitter
    surface "light" of material "light"."""
    return (face, ranges, surface, material)


def closed_room(scene, W, H, D, insets=(), extra=(), **room_args):
    """A closed room: `room` (its further arguments `room_args`), then the surfaces
    `insets` (from `inset`) in its holes, in the order given. Declares the shell of all
    the surfaces this added plus the surfaces `extra` (e.g. a floor made elsewhere) as
    the room, of volume W H D and floor area W D."""
    before = set(s[0] for s in scene.surfaces)
    holes = {}
    for face, ranges, _, _ in insets:
        holes.setdefault(face, []).append(ranges)
    hole_polys = room(scene, W, H, D, holes=holes, **room_args)
    unfilled = {face: iter(polys) for face, polys in hole_polys.items()}
    for face, _, surface, material in insets:
        scene.add(surface, material, next(unfilled[face]))
    added = [s[0] for s in scene.surfaces if s[0] not in before]
    scene.room_shell(W, H, D, added + list(extra))


def floor_tiles(W, D, nx, nz, y=0.0, sign=+1):
    """The nx x nz grid of equal tiles of the horizontal rectangle [0, W] x [0, D] at
    height y (normal sign * e_y), row by row along z: yields (i, j, polygon), i along x,
    j along z."""
    for j in range(nz):
        for i in range(nx):
            rect = {"x": (W * i / nx, W * (i + 1) / nx), "z": (D * j / nz, D * (j + 1) / nz)}
            yield i, j, aa_rect("y", y, sign, rect)


def checkerboard(scene, W, D, nx, nz, light, dark):
    """A floor of nx x nz tiles, tile (i, j) of the surface and material `light`
    (a (surface, material) pair) where i + j is even and of `dark` where it is odd."""
    for i, j, tile in floor_tiles(W, D, nx, nz):
        surface, material = light if (i + j) % 2 == 0 else dark
        scene.add(surface, material, tile)


def generate(build, script):
    """A generate.py's main: builds the scene (`build()`), writes it beside `script`
    (the generate.py's __file__) and prints its summary line."""
    s = build()
    s.write(os.path.dirname(os.path.abspath(script)))
    print(s.summary())


def leaning_slab(x0, x1, length, thick, angle_deg, z_wall=0.0):
    """A slab spanning x0..x1 whose lower edge rests on the floor (y = 0) and whose
    upper edge touches the wall z = z_wall, at angle_deg from the floor, leaning
    towards -z. Profile in (z, y): A on the floor, B on the wall, C = B + t m,
    D = A + t m, m the slab's upper normal. Faces (outward): 'upper', 'under',
    'foot' (the end on the floor side), 'top_end', 'left', 'right'."""
    t = math.radians(angle_deg)
    c, s_ = math.cos(t), math.sin(t)
    A = (z_wall + length * c, 0.0)
    B = (z_wall, length * s_)
    m = (s_, c)
    C = (B[0] + thick * m[0], B[1] + thick * m[1])
    Dp = (A[0] + thick * m[0], A[1] + thick * m[1])
    prof = [A, B, C, Dp]
    P = lambda x, q: (x, q[1], q[0])
    centre = (0.5 * (x0 + x1), sum(q[1] for q in prof) / 4, sum(q[0] for q in prof) / 4)
    faces = {}
    for (i, j), name in {(0, 1): "under", (1, 2): "top_end", (2, 3): "upper", (3, 0): "foot"}.items():
        quad = [P(x0, prof[i]), P(x0, prof[j]), P(x1, prof[j]), P(x1, prof[i])]
        faces[name] = orient(quad, sub(centroid(quad), centre))
    faces["left"] = orient([P(x0, q) for q in prof], (-1, 0, 0))
    faces["right"] = orient([P(x1, q) for q in prof], (1, 0, 0))
    vol = _closed_volume(list(faces.values()))
    if abs(vol - (x1 - x0) * length * thick) > 1e-9 * max(1.0, vol):
        raise SceneError("leaning_slab winding is wrong (volume %g)" % vol)
    return faces


def table_faces(x0, x1, z0, z1, top_y, thick, leg, inset):
    """A table (or stool): a board from top_y - thick to top_y over [x0, x1] x [z0, z1]
    on four square legs of side `leg`, `inset` from the board's edges. The legs' tops
    (on the board's underside) and bottoms (on the floor) are omitted. Returns
    {'top': poly, 'bottom': poly, 'edges': [4 polys], 'legs': [16 polys]}."""
    r = lambda v: round(v, 9)
    y0 = r(top_y - thick)
    board = box(x0, x1, y0, top_y, z0, z1)
    out = {"top": board.pop("top"), "bottom": board.pop("bottom"), "edges": list(board.values()), "legs": []}
    for lx in (r(x0 + inset), r(x1 - inset - leg)):
        for lz in (r(z0 + inset), r(z1 - inset - leg)):
            out["legs"] += list(box(lx, r(lx + leg), 0.0, y0, lz, r(lz + leg), omit=("bottom", "top")).values())
    return out
