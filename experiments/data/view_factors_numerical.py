#!/usr/bin/env python3
"""Unoccluded view factors that Howell's catalogue has no closed form for,
computed to ~1e-12 by an independent method: mpmath's tanh-sinh quadrature
(double-exponential, robust at the edge singularity of polygons that share an
edge) of the exact point-to-polygon kernel (Lambert's contour integral) over
the emitting polygon, F_ij = (1/A_i) ∫_{A_i} F(x → A_j) dA.

The method is checked first against two of Howell's closed forms (C-11 and
C-14); the script refuses to write if either is off by more than 1e-11.

    python3 experiments/data/view_factors_numerical.py   # writes view_factors_numerical.json
"""
import json
import math
import os
import time

import mpmath as mp

mp.mp.dps = 20


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a):
    return mp.sqrt(dot(a, a))


def newell(poly):
    n = [0.0, 0.0, 0.0]
    for k in range(len(poly)):
        a, b = poly[k], poly[(k + 1) % len(poly)]
        n[0] += (a[1] - b[1]) * (a[2] + b[2])
        n[1] += (a[2] - b[2]) * (a[0] + b[0])
        n[2] += (a[0] - b[0]) * (a[1] + b[1])
    return n


def point_to_polygon(x, n, poly):
    """Lambert: F = |Σ_k n · (R_k × R_k+1) / |R_k × R_k+1| · angle(R_k, R_k+1)| / 2π."""
    total = mp.mpf(0)
    m = len(poly)
    for k in range(m):
        r0 = sub(poly[k], x)
        r1 = sub(poly[(k + 1) % m], x)
        c = cross(r0, r1)
        cn = norm(c)
        if cn == 0:
            continue
        angle = mp.atan2(cn, dot(r0, r1))
        total += dot(n, c) / cn * angle
    return abs(total) / (2 * mp.pi)


def polygon_to_polygon(pi, pj):
    """F_ij over a quadrilateral p_i parametrised bilinearly on [0, 1]²."""
    p00, p10, p11, p01 = [[mp.mpf(c) for c in v] for v in pi]
    pj = [[mp.mpf(c) for c in v] for v in pj]
    nrm = newell(pi)
    area = math.sqrt(sum(c * c for c in nrm)) / 2
    n = [mp.mpf(c) / (2 * area) for c in nrm]

    def at(u, v):
        return [
            (1 - u) * (1 - v) * p00[k] + u * (1 - v) * p10[k] + u * v * p11[k] + (1 - u) * v * p01[k]
            for k in range(3)
        ]

    def jac(u, v):
        du = [(1 - v) * (p10[k] - p00[k]) + v * (p11[k] - p01[k]) for k in range(3)]
        dv = [(1 - u) * (p01[k] - p00[k]) + u * (p11[k] - p10[k]) for k in range(3)]
        return norm(cross(du, dv))

    f = lambda u, v: jac(u, v) * point_to_polygon(at(u, v), n, pj)
    return mp.quad(f, [0, 1], [0, 1], method="tanh-sinh") / area, area


def facing(pi, pj):
    """Orders p_j's vertices so that its normal faces p_i's centroid, and back."""
    ci = [sum(v[k] for v in pi) / len(pi) for k in range(3)]
    if dot(newell(pj), sub(ci, pj[0])) < 0:
        pj = pj[::-1]
    cj = [sum(v[k] for v in pj) / len(pj) for k in range(3)]
    if dot(newell(pi), sub(cj, pi[0])) < 0:
        pi = pi[::-1]
    return pi, pj


def hinge(degrees):
    """Two unit squares sharing the edge x = z = 0, y ∈ [0, 1], the planes `degrees` apart."""
    a = math.radians(degrees)
    d = [math.cos(a), 0.0, math.sin(a)]
    pi = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]
    pj = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [d[0], 1.0, d[2]], [d[0], 0.0, d[2]]]
    return facing(pi, pj)


def case(name, pi, pj, note):
    t = time.time()
    f_ij, a_i = polygon_to_polygon(pi, pj)
    a_j = math.sqrt(sum(c * c for c in newell(pj))) / 2
    print(f"{name}: F_ij = {mp.nstr(f_ij, 16)} ({time.time() - t:.1f} s)")
    return {
        "name": name,
        "poly_i": pi,
        "poly_j": pj,
        "area_i": a_i,
        "area_j": a_j,
        "F_ij": float(f_ij),
        "F_ji": float(f_ij) * a_i / a_j,
        "source": note,
    }


def main():
    unit = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]
    # The method against Howell's closed forms.
    checks = [
        ("C-11 opposed unit squares 1 apart", *facing(unit, [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]]), 0.19982489569838732),
        ("C-14 perpendicular unit squares, shared edge", *hinge(90.0), 0.20004377607540316),
    ]
    for name, pi, pj, exact in checks:
        f, _ = polygon_to_polygon(pi, pj)
        err = abs(float(f) - exact)
        print(f"check {name}: {mp.nstr(f, 17)} vs {exact} ({err:.1e})")
        if err > 1e-11:
            raise SystemExit(f"the method misses {name} by {err:.1e}: not writing")
    how = "mpmath tanh-sinh quadrature of Lambert's point-to-polygon kernel (20 digits), checked against Howell C-11 and C-14 to 1e-11"
    cases = [
        case("hinge_60deg_unit_squares", *hinge(60.0), how),
        case("hinge_120deg_unit_squares", *hinge(120.0), how),
        case("hinge_30deg_unit_squares", *hinge(30.0), how),
        case(
            "perpendicular_half_shared_edge",
            *facing(unit, [[0.0, 0.5, 0.0], [0.0, 1.5, 0.0], [0.0, 1.5, 1.0], [0.0, 0.5, 1.0]]),
            how,
        ),
        case(
            "skewed_squares",
            *facing(
                unit,
                [[0.2, 0.1, 0.3], [1.1, 0.4, 0.5], [0.9, 1.3, 1.2], [0.0, 1.0, 1.0]],
            ),
            how,
        ),
    ]
    doc = {
        "description": "Unoccluded diffuse view factors between polygons that share an edge at various angles, or share part of one, or are skewed: cases without a closed form in Howell's catalogue. "
        + how
        + ". Vertices counter-clockwise about each polygon's normal; normals face each other. F_ji = A_i F_ij / A_j. Written by view_factors_numerical.py.",
        "polygon_to_polygon": cases,
    }
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "view_factors_numerical.json")
    with open(out, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
