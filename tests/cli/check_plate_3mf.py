#!/usr/bin/env python3
"""An independent reader of `icomp plate`'s 3MF: Python's zipfile and ElementTree only.

usage: check_plate_3mf.py PLATE.3mf KIT_DIR BED_X BED_Y GAP EXPECTED_PARTS

Checks, from the file alone (and kit.json for the connectors' directions): the zip and its
content types, one object per build item, EXPECTED_PARTS of them named <mesh>/<slot> after a kit
component, each item on its plate's bed (the beds side by side along +X, 20 mm apart, the plate
from the item's icomp:plate metadata) and resting on it (lowest point at z = 0), no two parts of
one plate closer than GAP seen from above (convex hulls of the transformed vertices, separated by
the separating-axis test, distance from vertex-edge pairs), and no male connector pointing at
the bed. Prints a summary; exits 1 with the first problem.
"""
import json
import math
import sys
import zipfile
import xml.etree.ElementTree as ET

CORE = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
SPACING = 20.0


def fail(message):
    print("check_plate_3mf: " + message)
    sys.exit(1)


def hull(points):
    pts = sorted(set(points))
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def separated(a, b):
    for poly, other in ((a, b), (b, a)):
        for i in range(len(poly)):
            (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
            nx, ny = y1 - y0, x0 - x1  # outward for a counter-clockwise polygon
            if all((p[0] - x0) * nx + (p[1] - y0) * ny > 0 for p in other):
                return True
    return False


def point_segment(p, a, b):
    ex, ey = b[0] - a[0], b[1] - a[1]
    l2 = ex * ex + ey * ey
    t = 0.0 if l2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / l2))
    return math.hypot(a[0] + t * ex - p[0], a[1] + t * ey - p[1])


def distance(a, b):
    if not separated(a, b):
        return 0.0
    return min(min(point_segment(p, q[i], q[(i + 1) % len(q)]) for p in s for i in range(len(q))) for s, q in ((a, b), (b, a)))


def main():
    path, kit_dir = sys.argv[1], sys.argv[2]
    bed_x, bed_y, gap, expected = float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]), int(sys.argv[6])
    with zipfile.ZipFile(path) as z:
        if z.testzip() is not None:
            fail("a zip entry's CRC is wrong")
        names = set(z.namelist())
        for need in ("[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"):
            if need not in names:
                fail("no " + need)
        model = ET.fromstring(z.read("3D/3dmodel.model"))
    if model.get("unit") != "millimeter":
        fail("unit is " + str(model.get("unit")))
    kit = json.load(open(kit_dir + "/kit.json"))
    components = {c["id"]: c for c in kit["components"]}
    borders = {b["name"]: b for b in kit["borders"]}
    objects = {}
    for o in model.find(CORE + "resources").findall(CORE + "object"):
        verts = [(float(v.get("x")), float(v.get("y")), float(v.get("z"))) for v in o.find(CORE + "mesh").find(CORE + "vertices")]
        objects[o.get("id")] = (o.get("name"), verts)
    items = model.find(CORE + "build").findall(CORE + "item")
    if len(items) != expected or len(objects) != expected:
        fail("%d items and %d objects, expected %d parts" % (len(items), len(objects), expected))
    placed = []  # (plate, name, hull)
    males = {"up": 0, "sideways": 0, "down": 0}
    for item in items:
        name, verts = objects[item.get("objectid")]
        if name not in components:
            fail("object %s names no component of the kit" % name)
        m = [float(x) for x in item.get("transform").split()]
        if len(m) != 12:
            fail("item %s: transform of %d numbers" % (name, len(m)))
        meta = {e.get("name"): e.text for e in item.iter(CORE + "metadata")}
        plate = int(meta.get("icomp:plate", "0"))
        if plate < 1:
            fail("item %s has no icomp:plate" % name)
        # 3MF: p' = p · M for the row vector p = (x, y, z, 1), M's rows m00..m02, m10.., m20.., m30..
        def apply(p):
            return tuple(p[0] * m[c] + p[1] * m[3 + c] + p[2] * m[6 + c] + m[9 + c] for c in range(3))
        pts = [apply(v) for v in verts]
        x0 = (plate - 1) * (bed_x + SPACING)
        zmin = min(p[2] for p in pts)
        if abs(zmin) > 1e-6:
            fail("%s: lowest point at z = %g, not on the bed" % (name, zmin))
        if min(p[0] for p in pts) < x0 - 1e-6 or max(p[0] for p in pts) > x0 + bed_x + 1e-6 or \
           min(p[1] for p in pts) < -1e-6 or max(p[1] for p in pts) > bed_y + 1e-6:
            fail("%s lies partly off plate %d" % (name, plate))
        for conn in components[name]["connections"]:
            if conn["role"] != "male":
                continue
            frame = conn["frame"]  # the border frame → component matrix, 16 numbers column-major
            z = frame[8:11]
            if borders[conn["border"]]["slot_a"] != components[name]["slot"]:
                z = [-c for c in z]
            up = z[0] * m[2] + z[1] * m[5] + z[2] * m[8]
            males["up" if up > 0.5 else "down" if up < -0.5 else "sideways"] += 1
        placed.append((plate, name, hull([(p[0], p[1]) for p in pts])))
    if males["down"]:
        fail("%d male connectors point at the bed" % males["down"])
    closest = math.inf
    for i in range(len(placed)):
        for j in range(i + 1, len(placed)):
            if placed[i][0] != placed[j][0]:
                continue
            d = distance(placed[i][2], placed[j][2])
            closest = min(closest, d)
            if d < gap - 1e-6:
                fail("%s and %s are %.3f mm apart on plate %d (gap %g)" % (placed[i][1], placed[j][1], d, placed[i][0], gap))
    plates = len({p[0] for p in placed})
    print("check_plate_3mf: %d parts on %d plates, closest two %.2f mm apart (gap %g); male connectors up %d, sideways %d, down 0"
          % (len(placed), plates, closest, gap, males["up"], males["sideways"]))


main()
