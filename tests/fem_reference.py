#!/usr/bin/env python3
"""Independent linear-elasticity reference solve with scikit-fem (skfem).

Solves K u = f on the given trilinear hexahedral (hex8) mesh, so it can be
compared directly with the Rust voxel solver: same mesh, same nodal loads,
same supports, same discretisation (ElementVector(ElementHex1), full 2x2x2
Gauss integration, which is exact for the stiffness of the cube-shaped
elements).

Usage:  python3 tests/fem_reference.py INPUT.json OUTPUT.json

INPUT.json:
  nodes          [[x, y, z], ...]      world coordinates, metres
  elements       [[n0..n7], ...]       node indices per hexahedron; local corner
                                       a = ax + 2*ay + 4*az sits at
                                       p0 + h*(ax*e1 + ay*e2 + az*e3) for a
                                       right-handed orthonormal frame e1,e2,e3
                                       (may be rotated w.r.t. the world axes)
  youngs_modulus E [Pa], poisson_ratio nu
  fixed          [[node, comp], ...]   comp 0/1/2 = world x/y/z displacement = 0
  forces         [[fx, fy, fz], ...]   assembled nodal load per node [N], used as is
OUTPUT.json:
  displacement [[ux, uy, uz], ...] per node in INPUT node order [m],
  max_deflection (max |u|), max_node, dofs (free dofs), solver, seconds (solve).

skfem's hex8 vertex order (MeshHex1 docstring / default doflocs) puts local
vertex i at unit-cube corner
  (0,0,0) (0,0,1) (0,1,0) (1,0,0) (0,1,1) (1,0,1) (1,1,0) (1,1,1),
so skfem local i = our local PERM[i] with PERM = [0, 4, 2, 1, 6, 5, 3, 7].
This is checked at run time: det(dx/dX) at every quadrature point must equal
the value of skfem's own unit-cube mesh scaled by h^3 (right sign, exact
volume), which rejects any wrong or mirrored permutation.
Only numpy, scipy and scikit-fem are needed (pyamg is used if installed, for
very large systems only).
"""
import json
import sys
import time

import numpy as np
import scipy.sparse.linalg as spl
import skfem
from skfem import Basis, ElementHex1, ElementVector, MeshHex, asm, condense
from skfem.models.elasticity import lame_parameters, linear_elasticity

PERM = [0, 4, 2, 1, 6, 5, 3, 7]  # skfem local vertex i  <-  our local vertex PERM[i]
INTORDER = 3                     # -> 2-point Gauss-Legendre per direction (2x2x2)
DIRECT_MAX_DOFS = 100_000


def build_mesh(nodes, elements):
    p = np.ascontiguousarray(np.asarray(nodes, dtype=np.float64).T)      # (3, N)
    t = np.ascontiguousarray(np.asarray(elements, dtype=np.int64)[:, PERM].T)  # (8, E)
    # MeshHex keeps p and t as given (sort_t=False): vertex k of the skfem mesh
    # is our node k, so nodal_dofs map straight back to our node order.
    return MeshHex(p, t)


def check_orientation(mesh, basis, nodes, elements):
    """det(J) must be the reference unit-cube value times h^3 everywhere."""
    ref = MeshHex()  # skfem's own correctly-numbered unit cube
    sign = np.sign(ref.mapping().detDF(basis.X)[0, 0])
    nodes = np.asarray(nodes, dtype=np.float64)
    el = np.asarray(elements)
    h = np.linalg.norm(nodes[el[:, 1]] - nodes[el[:, 0]], axis=1)  # ax edge
    det = mesh.mapping().detDF(basis.X)                          # (E, nqp)
    err = np.abs(det - sign * h[:, None] ** 3) / h[:, None] ** 3
    if err.max() > 1e-8:
        bad = int(np.argmax(err.max(axis=1)))
        raise SystemExit(f"element {bad}: Jacobian mismatch (rel err {err.max():.3e}); "
                         "bad node ordering or non-cubic element")
    return float(h.min()), float(h.max())


def solve(data):
    nodes, elements = data["nodes"], data["elements"]
    n = len(nodes)
    mesh = build_mesh(nodes, elements)
    basis = Basis(mesh, ElementVector(ElementHex1()), intorder=INTORDER)
    assert basis.X.shape[1] == 8, "expected 2x2x2 Gauss rule"
    check_orientation(mesh, basis, nodes, elements)

    lam, mu = lame_parameters(float(data["youngs_modulus"]), float(data["poisson_ratio"]))
    K = asm(linear_elasticity(lam, mu), basis).tocsr()

    nd = basis.nodal_dofs                              # (3, N): dof of (component, node)
    f = np.zeros(basis.N)
    F = np.asarray(data["forces"], dtype=np.float64).reshape(n, 3)
    for c in range(3):
        f[nd[c]] = F[:, c]

    D = set(int(nd[c, k]) for k, c in data["fixed"])
    used = np.zeros(n, bool)
    used[np.asarray(elements).ravel()] = True          # nodes in no element: fix them
    D.update(int(d) for d in nd[:, ~used].ravel())
    D = np.array(sorted(D), dtype=np.int64)

    A, b, _, I = condense(K, f, D=D)  # I: free dofs (sorted)
    A = A.tocsc()
    t0 = time.perf_counter()
    if A.shape[0] <= DIRECT_MAX_DOFS:
        xi = spl.spsolve(A, b, permc_spec="MMD_AT_PLUS_A")
        name = "scipy.sparse.linalg.spsolve (SuperLU, MMD_AT_PLUS_A)"
    else:
        try:
            import pyamg
            M = pyamg.smoothed_aggregation_solver(A.tocsr()).aspreconditioner()
            name = "scipy cg + pyamg SA preconditioner, rtol 1e-12"
        except ImportError:
            M = spl.LinearOperator(A.shape, matvec=lambda v, d=1.0 / A.diagonal(): d * v)
            name = "scipy cg + Jacobi preconditioner, rtol 1e-12"
        xi, info = spl.cg(A, b, rtol=1e-12, atol=0.0, maxiter=100_000, M=M)
        if info != 0:
            raise SystemExit(f"cg did not converge (info={info})")
    seconds = time.perf_counter() - t0
    res = np.linalg.norm(A @ xi - b) / max(np.linalg.norm(b), 1e-300)

    u = np.zeros(basis.N)
    u[I] = xi
    U = np.stack([u[nd[c]] for c in range(3)], axis=1)  # (N, 3), our node order
    mag = np.linalg.norm(U, axis=1)
    k = int(np.argmax(mag))
    return {
        "displacement": U.tolist(),
        "max_deflection": float(mag[k]),
        "max_node": k,
        "dofs": int(len(I)),
        "solver": f"{name}; skfem {skfem.__version__}; rel residual {res:.2e}",
        "seconds": seconds,
    }


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit("usage: python3 tests/fem_reference.py INPUT.json OUTPUT.json")
    with open(sys.argv[1]) as fh:
        data = json.load(fh)
    out = solve(data)
    with open(sys.argv[2], "w") as fh:
        json.dump(out, fh)
