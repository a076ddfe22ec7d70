#!/usr/bin/env python3
"""Pickup on meshes softgrasp did not make: gmsh (PyPI `gmsh`) tetrahedralizes a pear and an
egg, writes them in its own default .msh 4.1 format, and `softgrasp pickup --mesh` runs on each.

    cargo build --release -p softgrasp-cli
    python3 bench/foreign_meshes.py [--bin target/release/softgrasp] [--out out/foreign] [--sizes 6,4,2.5]

Installs `gmsh` into bench/.venv-gmsh on first use (no system packages needed). Shapes:
- pear: a 30 mm sphere (centre 30 mm up) fused with an 18 mm sphere 38 mm above it and 4 mm
  off the axis (OpenCASCADE boolean), so it is neither symmetric nor convex;
- egg: the unit sphere dilated to semi-axes 21 × 21 × 28 mm.
Mesh size h (mm) sets gmsh's MeshSizeMin = MeshSizeMax. Material E = 3e4 Pa, ν = 0.4,
ρ = 1000 kg/m³; every other pickup setting is the default (for a file: μ = 0.5, R = 10 mm).
Prints one line per run (tets, outcome, depth, wall time) and keeps each run's JSON and log in
OUT; the run on the egg at the middle size also writes its pictures (`--out`).
"""
import argparse
import json
import os
import subprocess
import sys
import time

from peer_venv import ensure_venv

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv-gmsh")


def mesh(shape, h, path):
    import gmsh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(shape)
    occ = gmsh.model.occ
    if shape == "pear":
        a = occ.addSphere(0, 0, 0.030, 0.030)
        b = occ.addSphere(0.004, 0, 0.068, 0.018)
        occ.fuse([(3, a)], [(3, b)])
    else:
        s = occ.addSphere(0, 0, 0, 1.0)
        occ.dilate([(3, s)], 0, 0, 0, 0.021, 0.021, 0.028)
        occ.translate([(3, s)], 0.0, 0.0, 0.028)
    occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMin", h)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    gmsh.model.mesh.generate(3)
    gmsh.write(path)
    gmsh.finalize()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(HERE, "..", "target", "release", "softgrasp"))
    ap.add_argument("--out", default=os.path.join(HERE, "..", "out", "foreign"))
    ap.add_argument("--sizes", default="6,4,2.5", help="gmsh mesh sizes, mm [%(default)s]")
    ap.add_argument("--timeout", type=float, default=300.0)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    sizes = [float(s) for s in args.sizes.split(",")]
    print(f"{'mesh':<14} {'tets':>7} {'outcome':<22} {'depth mm':>8} {'wall s':>7}")
    for shape in ("egg", "pear"):
        for h in sizes:
            name = f"{shape}_{h:g}mm"
            msh = os.path.join(args.out, name + ".msh")
            mesh(shape, h / 1000.0, msh)
            js = os.path.join(args.out, name + ".json")
            cmd = [args.bin, "pickup", "--mesh", msh, "--young", "3e4", "--poisson", "0.4",
                   "--density", "1000", "--json", js]
            if shape == "egg" and h == sizes[len(sizes) // 2]:
                cmd += ["--out", os.path.join(args.out, name)]
            t0 = time.time()
            with open(os.path.join(args.out, name + ".log"), "w") as log:
                try:
                    rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, timeout=args.timeout).returncode
                except subprocess.TimeoutExpired:
                    rc = None
            wall = time.time() - t0
            tets, outcome, depth = "?", "timeout" if rc is None else f"exit {rc}", ""
            if rc in (0, 1) and os.path.exists(js):
                r = json.load(open(js))["results"]
                tets = r["mesh"][1]
                outcome = "lifted" if r["success"] else r["reason"]["reason"]
                d = r.get("squeeze_depth")
                depth = f"{1e3 * d:.2f}" if d is not None else "—"
            print(f"{name:<14} {tets:>7} {outcome:<22} {depth:>8} {wall:>7.2f}", flush=True)


if __name__ == "__main__":
    ensure_venv(VENV, ["gmsh"], "gmsh")
    main()
