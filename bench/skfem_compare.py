#!/usr/bin/env python3
"""softgrasp FEM vs scikit-fem on the same mesh and the same problem, in one run.

Problem: a column 0.1 x 0.1 x 0.2 m (E = 1 MPa, nu = 0.3, rho = 1000 kg/m^3) under its own
weight (g = 9.8 m/s^2 along -z), base z = 0 fixed. Mesh: n x n x 2n cells, each split into the
same 6 Kuhn tetrahedra; it is written once as Gmsh 2.2 and read by softgrasp, and scikit-fem gets
the identical node and tet arrays.

Timed:
  softgrasp   `softgrasp static --mesh FILE --json OUT` -> results' timing.solve_s: assembly,
              constraint removal, ordering + Cholesky, solve, post-processing (stress, reactions,
              energy); mesh reading is excluded.
  scikit-fem  asm(linear_elasticity) + asm(gravity) + condense + solve: scipy's default direct
              solver, and (--pcg) conjugate gradients preconditioned by the diagonal (Jacobi; what
              skfem's solver_iter_pcg + build_pc_diag do) to a relative residual 1e-10, the path
              a scikit-fem user picks at this size; mesh and basis construction excluded. Run
              with OPENBLAS_NUM_THREADS=1 (the script sets it) so that neither side gets more
              cores than the other's default.
  softgrasp --solver direct|cg (issue #13) is timed for each.
Both max |u| are printed: same discretization (P1, lumped = consistent gravity for P1), so they
must agree to solver precision.

Usage: python3 bench/skfem_compare.py [--softgrasp PATH] [--sizes 10,20] [--pcg] [--no-direct]
Creates bench/.venv and installs scikit-fem + scipy there on first use.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from peer_venv import ensure_venv

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")


def kuhn_box(l, n):
    import numpy as np

    nx, ny, nz = n
    i, j, k = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij")
    # Node id = i + (nx+1) (j + (ny+1) k), x fastest: the order of the Rust helpers.
    order = np.argsort((i + (nx + 1) * (j + (ny + 1) * k)).ravel())
    pts = np.stack([l[0] * i / nx, l[1] * j / ny, l[2] * k / nz], axis=-1).reshape(-1, 3)[order]

    def nid(a, b, c):
        return a + (nx + 1) * (b + (ny + 1) * c)

    perms = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
    ci, cj, ck = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    # Cells in the Rust loop order (k outer, then j, then i).
    ci, cj, ck = (a.transpose(2, 1, 0).ravel() for a in (ci, cj, ck))
    tets = []
    for p in perms:
        c = [ci.copy(), cj.copy(), ck.copy()]
        t = [nid(*c)]
        for ax in p:
            c[ax] = c[ax] + 1
            t.append(nid(*c))
        tets.append(np.stack(t, axis=1))
    tets = np.stack(tets, axis=1).reshape(-1, 4)
    a, b, c, d = (pts[tets[:, q]] for q in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)
    neg = vol < 0
    tets[neg, 1], tets[neg, 2] = tets[neg, 2].copy(), tets[neg, 1].copy()
    return pts, tets


def write_msh(path, pts, tets):
    with open(path, "w") as f:
        f.write("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n%d\n" % len(pts))
        for q, p in enumerate(pts):
            f.write("%d %.17g %.17g %.17g\n" % (q + 1, p[0], p[1], p[2]))
        f.write("$EndNodes\n$Elements\n%d\n" % len(tets))
        for q, t in enumerate(tets):
            f.write("%d 4 2 0 1 %d %d %d %d\n" % (q + 1, t[0] + 1, t[1] + 1, t[2] + 1, t[3] + 1))
        f.write("$EndElements\n")


def run_skfem(pts, tets, E, nu, rho, g, method="direct"):
    import numpy as np
    import scipy.sparse.linalg as spla
    from skfem import Basis, ElementTetP1, ElementVector, LinearForm, MeshTet, asm, condense, solve
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    mesh = MeshTet(pts.T.copy(), tets.T.copy())
    basis = Basis(mesh, ElementVector(ElementTetP1()))

    @LinearForm
    def weight(v, w):
        return -rho * g * v.value[2]

    t0 = time.perf_counter()
    K = asm(linear_elasticity(*lame_parameters(E, nu)), basis)
    f = asm(weight, basis)
    fixed = basis.get_dofs(lambda x: x[2] < 1e-9)
    if method == "direct":
        u = solve(*condense(K, f, D=fixed))
    else:
        A, b, x, I = condense(K, f, D=fixed)
        d = A.diagonal()
        M = spla.LinearOperator(A.shape, matvec=lambda r: r / d)
        try:
            xi, info = spla.cg(A, b, rtol=1e-10, M=M, maxiter=20000)
        except TypeError:  # scipy < 1.12
            xi, info = spla.cg(A, b, tol=1e-10, M=M, maxiter=20000)
        if info != 0:
            raise RuntimeError(f"scipy cg did not converge (info {info})")
        u = x.copy()
        u[I] = xi
    dt = time.perf_counter() - t0
    un = u[basis.nodal_dofs]  # 3 x N
    return dt, float(np.sqrt((un**2).sum(axis=0)).max())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--softgrasp", default=os.path.join(HERE, "..", "target", "release", "softgrasp"))
    ap.add_argument("--sizes", default="10,20", help="n for n x n x 2n cells (6 tets each)")
    ap.add_argument("--pcg", action="store_true", help="also time softgrasp --solver cg and scipy's Jacobi-PCG")
    ap.add_argument("--no-direct", action="store_true", help="skip both direct solvers")
    args = ap.parse_args()
    E, nu, rho, g = 1.0e6, 0.3, 1000.0, 9.8
    import platform

    import scipy
    import skfem

    print(f"scikit-fem {skfem.__version__}, scipy {scipy.__version__}, python {platform.python_version()}; "
          f"softgrasp {args.softgrasp}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
          f"load average {os.getloadavg()[0]:.1f}")
    methods = ([] if args.no_direct else [("direct", "direct")]) + ([("cg", "pcg-jacobi")] if args.pcg else [])
    print(f"{'tets':>8} {'dofs':>7} {'softgrasp':>18} {'scikit-fem':>20} {'ratio':>7} "
          f"{'max|u| softgrasp':>17} {'max|u| skfem':>13} {'rel.diff':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in [int(s) for s in args.sizes.split(",")]:
            pts, tets = kuhn_box([0.1, 0.1, 0.2], [n, n, 2 * n])
            msh = os.path.join(tmp, f"column_{n}.msh")
            write_msh(msh, pts, tets)
            out = os.path.join(tmp, "r.json")
            for sg_method, sk_method in methods:
                subprocess.check_call([args.softgrasp, "--quiet", "static", "--mesh", msh, "--young", str(E),
                                       "--poisson", str(nu), "--density", str(rho), "--g", str(g),
                                       "--fix", "z<1e-9", "--solver", sg_method, "--json", out])
                with open(out) as fh:
                    r = json.load(fh)
                t_sg = r["timing"]["solve_s"]
                u_sg = r["results"]["max_displacement"]
                t_sk, u_sk = run_skfem(pts, tets, E, nu, rho, g, sk_method)
                print(f"{len(tets):>8} {3 * len(pts):>7} {t_sg:>8.3f}s {sg_method:>8} {t_sk:>9.3f}s {sk_method:>10} "
                      f"{t_sk / t_sg:>6.1f}x {u_sg:>17.10e} {u_sk:>13.6e} {abs(u_sg - u_sk) / u_sk:>9.1e}", flush=True)


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    ensure_venv(VENV, ["scikit-fem", "scipy", "numpy"], "skfem, scipy, numpy")
    main()
