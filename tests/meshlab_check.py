"""Validates mesh files with MeshLab (pymeshlab); prints one JSON object per file.

Usage: python3 tests/meshlab_check.py FILE...
Used by tests/meshlab.rs; run scripts/setup first to install pymeshlab.
"""
import json
import sys

import pymeshlab


def check(path):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(path)
    topo = ms.get_topological_measures()
    geo = ms.get_geometric_measures()
    return {
        "file": path,
        "two_manifold": bool(topo["is_mesh_two_manifold"]),
        "boundary_edges": int(topo["boundary_edges"]),
        "components": int(topo["connected_components_number"]),
        "non_two_manifold_edges": int(topo["non_two_manifold_edges"]),
        "non_two_manifold_vertices": int(topo["non_two_manifold_vertices"]),
        "genus": int(topo["genus"]) if topo.get("genus") is not None else None,
        "volume": float(geo["mesh_volume"]) if "mesh_volume" in geo else None,
        "vertices": ms.current_mesh().vertex_number(),
        "faces": ms.current_mesh().face_number(),
    }


if __name__ == "__main__":
    print(json.dumps([check(p) for p in sys.argv[1:]]))
