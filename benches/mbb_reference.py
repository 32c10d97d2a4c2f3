"""Reference for the MBB benchmark: trimesh's oriented_bounds on the same mesh.

Usage: python3 benches/mbb_reference.py MESH.stl OURS_VOLUME
Prints trimesh's CPU time (median of 5) and its box volume next to ours.
"""
import sys
import time

import numpy as np
import trimesh

mesh = trimesh.load(sys.argv[1])
times = []
for _ in range(5):
    t = time.process_time()
    to_origin, extents = trimesh.bounds.oriented_bounds(mesh)
    times.append(time.process_time() - t)
volume = float(np.prod(extents))
print(f"trimesh oriented_bounds: {np.median(times):.3f} s CPU (median of 5), box volume {volume:.6f}")
if len(sys.argv) > 2:
    ours = float(sys.argv[2])
    print(f"swarmcast box volume {ours:.6f} = {ours / volume:.4f} × trimesh's")
