#!/usr/bin/env python3
"""The reference for `extract/<mode>_12_intersections` (benches/voxel.rs):
the same 12 intersections of the element with its first-pass cutters,
through the `manifold3d` Python package of the Manifold version build.rs
builds, on the same meshes (the OBJ files the bench wrote with
SWARMCAST_BENCH_CUTTERS=DIR, full double precision, read as Mesh64).

Like the Rust case, each intersection converts both meshes, intersects and
evaluates; the 12 run one after another (Manifold parallelises each one
over every core with TBB). Prints one line per mode:
    <mode> <mean ms> <runs> <volume sum>
Usage: manifold_reference.py DIR [MODE...]
"""
import pathlib
import sys
import time

import manifold3d
import numpy as np

EXPECTED_VERSION = "4.0.0"


def read_obj(path):
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            faces.append([int(x.split("/")[0]) - 1 for x in line.split()[1:4]])
    return np.array(vertices, dtype=np.float64), np.array(faces, dtype=np.uint64)


def intersections(element, cutters):
    volume = 0.0
    for v, f in cutters:
        a = manifold3d.Manifold(manifold3d.Mesh64(vert_properties=element[0], tri_verts=element[1]))
        b = manifold3d.Manifold(manifold3d.Mesh64(vert_properties=v, tri_verts=f))
        module = a ^ b
        if module.status() != manifold3d.Error.NoError:
            raise SystemExit(f"manifold3d: {module.status()}")
        volume += module.volume()
    return volume


def main():
    version = ".".join(str(x) for x in manifold3d.version()) if callable(manifold3d.version) else str(manifold3d.version)
    if version != EXPECTED_VERSION:
        raise SystemExit(f"manifold3d {version} installed, {EXPECTED_VERSION} needed (pip install manifold3d=={EXPECTED_VERSION})")
    root = pathlib.Path(sys.argv[1])
    modes = sys.argv[2:] or sorted(p.name for p in root.iterdir() if (p / "element.obj").exists())
    for mode in modes:
        d = root / mode
        element = read_obj(d / "element.obj")
        cutters = [read_obj(p) for p in sorted(d.glob("cutter_*.obj"))]
        volume = intersections(element, cutters)  # warm-up
        times = []
        deadline = time.perf_counter() + 5.0
        while len(times) < 10 or (time.perf_counter() < deadline and len(times) < 100):
            start = time.perf_counter()
            intersections(element, cutters)
            times.append(time.perf_counter() - start)
        print(f"{mode} {1e3 * sum(times) / len(times):.3f} {len(times)} {volume:.12g}")


if __name__ == "__main__":
    main()
