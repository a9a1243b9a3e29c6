#!/usr/bin/env python3
"""Writes scenes/mirror-hall.gltf, the sample glTF 2.0 scene (Python standard library only).

A floor, a mirror back wall and a mirror side wall, a red box, and a pedestal (a parent node,
moved and turned about y) carrying a smaller blue box on top (a child node, moved, turned and
scaled again); a perspective camera placed by a matrix and one KHR_lights_punctual point light.
Every buffer is embedded as a base64 data URI, so the file stands alone.

    python3 scripts/make_sample_gltf.py [OUT]    # default scenes/mirror-hall.gltf
"""

import base64
import json
import math
import struct
import sys

# A unit cube centred on the origin: 8 corners, 12 triangles counter-clockwise seen from outside.
CUBE_POSITIONS = [
    (x, y, z) for z in (-0.5, 0.5) for y in (-0.5, 0.5) for x in (-0.5, 0.5)
]
# Corner i has x from bit 0, y from bit 1, z from bit 2; each face as two triangles.
CUBE_QUADS = [
    (1, 3, 7, 5),  # +x
    (0, 4, 6, 2),  # -x
    (2, 6, 7, 3),  # +y
    (0, 1, 5, 4),  # -y
    (4, 5, 7, 6),  # +z
    (0, 2, 3, 1),  # -z
]
CUBE_INDICES = [i for a, b, c, d in CUBE_QUADS for i in (a, b, c, a, c, d)]

# The floor (facing +y) and the two mirror walls (facing into the hall), as quads.
FLOOR = [(-5.0, 0.0, -3.0), (-5.0, 0.0, 5.0), (5.0, 0.0, 5.0), (5.0, 0.0, -3.0)]
BACK_WALL = [(-4.0, 0.0, -2.99), (4.5, 0.0, -2.99), (4.5, 3.0, -2.99), (-4.0, 3.0, -2.99)]
SIDE_WALL = [(-3.99, 0.0, 4.0), (-3.99, 0.0, -2.8), (-3.99, 3.0, -2.8), (-3.99, 3.0, 4.0)]
QUAD_INDICES = [0, 1, 2, 0, 2, 3]


def y_rotation(degrees):
    """The glTF quaternion [x, y, z, w] of a turn about +y."""
    h = math.radians(degrees) / 2
    return [0.0, math.sin(h), 0.0, math.cos(h)]


def look_at_matrix(eye, target, up=(0.0, 1.0, 0.0)):
    """Column-major 4x4 matrix of a glTF camera at `eye` looking at `target` (it looks down -z)."""

    def sub(a, b):
        return [a[i] - b[i] for i in range(3)]

    def norm(a):
        n = math.sqrt(sum(c * c for c in a))
        return [c / n for c in a]

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    z = norm(sub(eye, target))
    x = norm(cross(up, z))
    y = cross(z, x)
    return x + [0.0] + y + [0.0] + z + [0.0] + list(eye) + [1.0]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "scenes/mirror-hall.gltf"
    blob = bytearray()
    views, accessors = [], []

    def add(data, fmt, count, kind, component, target, minmax=None):
        """Appends `data` packed as one buffer view and an accessor of `count` elements; returns its index."""
        while len(blob) % 4:
            blob.append(0)
        offset = len(blob)
        blob.extend(struct.pack("<" + fmt * len(data), *data))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(blob) - offset, "target": target})
        acc = {"bufferView": len(views) - 1, "componentType": component, "count": count, "type": kind}
        if minmax:
            acc["min"], acc["max"] = minmax
        accessors.append(acc)
        return len(accessors) - 1

    def positions(points):
        flat = [c for p in points for c in p]
        lo = [min(p[i] for p in points) for i in range(3)]
        hi = [max(p[i] for p in points) for i in range(3)]
        return add(flat, "f", len(points), "VEC3", 5126, 34962, (lo, hi))

    cube_pos = positions(CUBE_POSITIONS)
    cube_idx = add(CUBE_INDICES, "H", len(CUBE_INDICES), "SCALAR", 5123, 34963)
    quad_idx = add(QUAD_INDICES, "H", len(QUAD_INDICES), "SCALAR", 5123, 34963)
    floor_pos = positions(FLOOR)
    back_pos = positions(BACK_WALL)
    side_pos = positions(SIDE_WALL)

    materials = [
        {"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.55, 0.55, 0.5, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.9}},
        {"name": "silver", "pbrMetallicRoughness": {"baseColorFactor": [0.92, 0.95, 1.0, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.0}},
        {"name": "orange", "pbrMetallicRoughness": {"baseColorFactor": [0.85, 0.45, 0.15, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.6}},
        {"name": "blue", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.35, 0.85, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5}},
        {"name": "red", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.15, 0.15, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5}},
    ]

    def prim(pos, idx, material):
        return {"attributes": {"POSITION": pos}, "indices": idx, "material": material, "mode": 4}

    meshes = [
        {"name": "floor", "primitives": [prim(floor_pos, quad_idx, 0)]},
        {"name": "mirror-walls", "primitives": [prim(back_pos, quad_idx, 1), prim(side_pos, quad_idx, 1)]},
        {"name": "orange-box", "primitives": [prim(cube_pos, cube_idx, 2)]},
        {"name": "blue-box", "primitives": [prim(cube_pos, cube_idx, 3)]},
        {"name": "red-box", "primitives": [prim(cube_pos, cube_idx, 4)]},
    ]
    nodes = [
        {"name": "floor", "mesh": 0},
        {"name": "mirrors", "mesh": 1},
        # The pedestal: a 1.2 x 1 x 1.2 box standing on the floor, turned 30 degrees.
        {"name": "pedestal", "mesh": 2, "translation": [0.6, 0.5, -0.4], "rotation": y_rotation(30.0),
         "scale": [1.2, 1.0, 1.2], "children": [3]},
        # On top of it (in the pedestal's frame): a smaller box turned another 45 degrees.
        {"name": "top-box", "mesh": 3, "translation": [0.0, 0.85, 0.0], "rotation": y_rotation(45.0),
         "scale": [0.5, 0.7, 0.5]},
        {"name": "red-box", "mesh": 4, "translation": [2.3, 0.45, 1.3], "rotation": y_rotation(-20.0),
         "scale": [0.9, 0.9, 0.9]},
        {"name": "camera", "camera": 0, "matrix": look_at_matrix((4.6, 2.6, 6.4), (-0.6, 0.9, -1.2))},
        {"name": "lamp", "translation": [1.5, 4.2, 2.8], "extensions": {"KHR_lights_punctual": {"light": 0}}},
    ]
    doc = {
        "asset": {"version": "2.0", "generator": "beamseg scripts/make_sample_gltf.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "lamp", "type": "point", "color": [1.0, 0.97, 0.9], "intensity": 40.0}]}},
        "scene": 0,
        "scenes": [{"name": "mirror-hall", "nodes": [0, 1, 2, 4, 5, 6]}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "cameras": [{"name": "view", "type": "perspective",
                     "perspective": {"yfov": math.radians(40.0), "aspectRatio": 4 / 3, "znear": 0.1}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    }
    with open(out, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"{out}: {len(blob)} bytes of buffer, {len(nodes)} nodes")


if __name__ == "__main__":
    main()
