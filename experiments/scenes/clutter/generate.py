#!/usr/bin/env python3
"""clutter (tuning): a cluttered scene of a few thousand small polygons.

A closed room 6 x 3 x 5 m, lit by two 0.8 x 0.8 m ceiling panels. Against the back
wall stand two bookcases (2 m wide, 2 m high, 0.35 m deep: two uprights and five
2 cm shelves, all flush against the wall) filled with books; two tables (1.6 x
0.8 m tops on 5 cm legs) carry grids of small boxes. Books and boxes are placed
by a seeded random.Random, with gaps of at least 5 mm between neighbours (no
contact but at the shelf or table top they stand on, whose face stays whole).

The many small polygons are grouped into a handful of surfaces: books_tops,
books_fronts, books_sides, books_backs, boxes_tops, boxes_sides, shelf_boards,
shelf_uprights, table_tops, table_undersides, table_legs.
"""
import os
import random
import sys

sys.dont_write_bytecode = True  # keep the scenes folder free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import objgen as og  # noqa: E402

SEED = 20240611


def r6(x):
    return round(x, 6)


def bookcase(s, rng, x0):
    """Uprights x0..x0+0.02 and x0+1.98..x0+2.0, shelves between them; all against z = 0."""
    depth, height, t = 0.35, 2.0, 0.02
    for xa in (x0, x0 + 2.0 - t):
        faces = og.box(r6(xa), r6(xa + t), 0.0, height, 0.0, depth, omit=("bottom", "back"))
        s.add("shelf_uprights", "shelf", list(faces.values()))
    shelf_y = [0.08, 0.48, 0.88, 1.28, 1.68]
    xi0, xi1 = r6(x0 + t), r6(x0 + 2.0 - t)
    for y in shelf_y:
        faces = og.box(xi0, xi1, y, r6(y + t), 0.0, 0.33, omit=("back", "left", "right"))
        s.add("shelf_boards", "shelf", list(faces.values()))
    books = 0
    for k, y in enumerate(shelf_y):
        base = r6(y + t)
        clear = (shelf_y[k + 1] - base) if k + 1 < len(shelf_y) else (height - base)
        x = xi0 + rng.uniform(0.005, 0.02)
        while True:
            w = rng.uniform(0.02, 0.06)
            if x + w > xi1 - 0.005:
                break
            h = rng.uniform(0.15, min(0.32, clear - 0.03))
            d = rng.uniform(0.15, 0.28)
            zb = 0.02
            faces = og.box(r6(x), r6(x + w), base, r6(base + h), zb, r6(zb + d), omit=("bottom",))
            s.add("books_tops", "book_top", faces["top"])
            s.add("books_fronts", "book_spine", faces["front"])
            s.add("books_sides", "book_side", [faces["left"], faces["right"]])
            s.add("books_backs", "book_side", faces["back"])
            books += 1
            x = x + w + rng.uniform(0.005, 0.015)
    return books


def table(s, rng, x0, z0):
    """A 1.6 x 0.8 m table (top y 0.72-0.75 on 5 cm legs) with a grid of small boxes."""
    w, d, top0, top1, leg = 1.6, 0.8, 0.72, 0.75, 0.05
    x1, z1 = r6(x0 + w), r6(z0 + d)
    tf = og.box(x0, x1, top0, top1, z0, z1)
    s.add("table_tops", "table", tf.pop("top"))
    s.add("table_undersides", "table", list(tf.values()))
    for lx in (x0 + 0.04, x1 - 0.04 - leg):
        for lz in (z0 + 0.04, z1 - 0.04 - leg):
            faces = og.box(r6(lx), r6(lx + leg), 0.0, top0, r6(lz), r6(lz + leg), omit=("bottom", "top"))
            s.add("table_legs", "leg", list(faces.values()))
    n = 0
    nx, nz = 8, 4
    cw, cd = (w - 0.04) / nx, (d - 0.04) / nz
    for i in range(nx):
        for j in range(nz):
            bw = rng.uniform(0.06, cw - 0.02)
            bd = rng.uniform(0.06, cd - 0.02)
            bh = rng.uniform(0.04, 0.25)
            bx = x0 + 0.02 + i * cw + rng.uniform(0.005, cw - bw - 0.005)
            bz = z0 + 0.02 + j * cd + rng.uniform(0.005, cd - bd - 0.005)
            faces = og.box(r6(bx), r6(bx + bw), top1, r6(top1 + bh), r6(bz), r6(bz + bd), omit=("bottom",))
            s.add("boxes_tops", "box_top", faces.pop("top"))
            s.add("boxes_sides", "box_side", list(faces.values()))
            n += 1
    return n


def build():
    W, H, D = 6.0, 3.0, 5.0
    rng = random.Random(SEED)
    s = og.Scene("clutter", "clutter: bookcases full of books and tables covered with small boxes, a few thousand "
                 "polygons in a handful of surfaces.", "tuning",
                 notes=["Room 6 x 3 x 5 m; bookcases x 0.5-2.5 and 3.5-5.5 against the back wall z = 0; tables at "
                        "x 0.8-2.4 and 3.4-5.0, z 2.6-3.4; lights x 1.6-2.4 and 3.6-4.4, z 2.1-2.9. "
                        "Placement: random.Random(%d)." % SEED])
    s.diffuse(wall=(0.70, 0.68, 0.64), floor=(0.42, 0.36, 0.30), ceiling=(0.80, 0.80, 0.80),
              shelf=(0.60, 0.46, 0.32))
    s.material("book_top", (0.72, 0.68, 0.58), comment="paper edges")
    s.diffuse(book_spine=(0.45, 0.20, 0.18), book_side=(0.50, 0.30, 0.22), table=(0.55, 0.42, 0.30),
              leg=(0.25, 0.25, 0.25), box_top=(0.70, 0.70, 0.62), box_side=(0.30, 0.45, 0.60))
    s.emitter("light", (12.0, 11.5, 10.5))
    og.closed_room(s, W, H, D, insets=[og.inset("ceiling", x=(1.6, 2.4), z=(2.1, 2.9)),
                                       og.inset("ceiling", x=(3.6, 4.4), z=(2.1, 2.9))])
    books = bookcase(s, rng, 0.5) + bookcase(s, rng, 3.5)
    boxes = table(s, rng, 0.8, 2.6) + table(s, rng, 3.4, 2.6)
    s.notes.append("%d books, %d boxes." % (books, boxes))
    s.set_camera((3.0, 2.2, 4.85), (3.0, 0.85, 1.3), fov=72)
    return s


if __name__ == "__main__":
    og.generate(build, __file__)
