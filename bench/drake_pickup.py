#!/usr/bin/env python3
"""softgrasp pickup vs Drake's deformable squeeze-and-lift of the same orange mesh, in one run.

Both codes get the orange preset of `softgrasp` (its tet mesh, rotated onto the same resting
facet that `softgrasp pickup` picks, E, nu, rho and mu as `softgrasp pickup --object orange`
reports them, fingertip radius R = the CLI default, g = 9.8 m/s^2).

softgrasp   `softgrasp pickup --object orange --json OUT`: quasi-static, exact Coulomb
            node-to-sphere contact; one run settles, squeezes in 0.5 mm steps per finger with a
            lift test after each, and lifts at the first pass. Its squeeze depth at the pass and
            its wall time (process, and the JSON's timing.time_s) are taken. It is also run with
            --tilt equal to the Drake fingers' tilt when that differs from softgrasp's default.
Drake       pydrake (PyPI package `drake`) MultibodyPlant, discrete, SAP solver, a DeformableModel
            with the orange (linear FEM on the same tets, Rayleigh stiffness damping), a rigid
            table box and two rigid sphere fingertips on PD-driven prismatic joints (a lift
            carriage on z, each finger along its squeeze direction). Dynamic simulation:
              settle    the orange is dropped from 0.2 mm onto the table and settles (once; its
                        state is the start of every depth run);
              place     fingertip centres on the horizontal axis through the settled centre of
                        mass (x, across the orange, as softgrasp's axis for this mesh), 1e-4 R
                        clear (softgrasp's gap) of the orange's boundary triangles (Drake's
                        contact surface; --placement node: of the nearest boundary node, as
                        softgrasp's rule);
              squeeze   each finger travels d along d_i = +-cos(tilt) x - sin(tilt) z (smooth
                        ramp), then holds;
              lift      the carriage rises by --lift (smooth ramp) and holds;
              success   at the end the orange's lowest node is above 0.8 * lift and its centre of
                        mass rose by at least 0.8 * lift (lifted with the fingers, not dropped).
            Depths are scanned upwards in the same 0.5 mm steps softgrasp uses; each depth is a
            separate simulation (a fresh plant started from the settled state); the scan stops at
            the first success. Timed: wall clock of each run (plant build + simulation) and of the
            settle, and the total to the minimal depth (settle + every run up to the pass).

Usage: python3 bench/drake_pickup.py [--softgrasp PATH] [--quick] [--json OUT] [--dt 2e-3] ...
Creates bench/.venv-drake and installs drake + numpy there on first use.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

from peer_venv import ensure_venv

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
VENV = os.path.join(HERE, ".venv-drake")
G = 9.8  # softgrasp's gravity (weight 1.868 N = rho * V * 9.8 for the orange)


# ---------------------------------------------------------------------------------------------
# softgrasp side


def run_softgrasp(exe, workdir, extra, tag):
    out = os.path.join(workdir, f"softgrasp_{tag}.json")
    t0 = time.perf_counter()
    subprocess.run([exe, "pickup", "--object", "orange", "-q", "--json", out] + extra, check=True)
    wall = time.perf_counter() - t0
    with open(out) as f:
        d = json.load(f)
    return d, wall


def read_vtu(path):
    """Points and tets of softgrasp's ASCII .vtu (UnstructuredGrid, tets only)."""
    import numpy as np

    text = open(path).read()

    def array(name_or_points):
        if name_or_points == "Points":
            m = re.search(r"<Points>\s*<DataArray[^>]*>(.*?)</DataArray>", text, re.S)
        else:
            m = re.search(r'<DataArray[^>]*Name="%s"[^>]*>(.*?)</DataArray>' % name_or_points,
                          text, re.S)
        if m is None:
            raise RuntimeError(f"{path}: no {name_or_points} array")
        return np.array(m.group(1).split(), dtype=float)

    pts = array("Points").reshape(-1, 3)
    conn = array("connectivity").astype(int)
    offsets = array("offsets").astype(int)
    types = array("types").astype(int)
    if not (types == 10).all() or not (np.diff(np.concatenate([[0], offsets])) == 4).all():
        raise RuntimeError(f"{path}: not a pure tet mesh")
    return pts, conn.reshape(-1, 4)


def orient_tets(pts, tets):
    import numpy as np

    a, b, c, d = (pts[tets[:, q]] for q in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0
    tets = tets.copy()
    neg = vol < 0
    tets[neg, 1], tets[neg, 2] = tets[neg, 2].copy(), tets[neg, 1].copy()
    return tets, np.abs(vol)


def write_vtk_legacy(path, pts, tets):
    """ASCII legacy VTK UNSTRUCTURED_GRID of tets (VTK_TETRA = 10): what geometry::Mesh reads."""
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("# vtk DataFile Version 2.0\nsoftgrasp orange preset (m)\nASCII\n")
        f.write("DATASET UNSTRUCTURED_GRID\n")
        f.write(f"POINTS {len(pts)} double\n")
        for p in pts:
            f.write(f"{p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n")
        f.write(f"CELLS {len(tets)} {5 * len(tets)}\n")
        for t in tets:
            f.write(f"4 {t[0]} {t[1]} {t[2]} {t[3]}\n")
        f.write(f"CELL_TYPES {len(tets)}\n")
        f.write("10\n" * len(tets))
    os.replace(tmp, path)


def boundary_faces(tets):
    import numpy as np

    faces = np.concatenate([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]],
                            tets[:, [1, 2, 3]]])
    fs = np.sort(faces, axis=1)
    uniq, counts = np.unique(fs, axis=0, return_counts=True)
    return uniq[counts == 1]


def surface_samples(q, faces, n=24):
    """Points on the boundary triangles (barycentric grid, n subdivisions per edge): the
    distance to them is the distance to Drake's contact surface to ~1e-6 m here."""
    import numpy as np

    p = q.T
    w = np.array([(i / n, j / n, 1 - (i + j) / n) for i in range(n + 1)
                  for j in range(n + 1 - i)])
    a, b, c = (p[faces[:, k]] for k in range(3))
    return (w[None, :, 0:1] * a[:, None] + w[None, :, 1:2] * b[:, None]
            + w[None, :, 2:3] * c[:, None]).reshape(-1, 3)


# ---------------------------------------------------------------------------------------------
# Drake side


def smoothstep(s):
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s), (6.0 * s * (1.0 - s))


class Plan:
    """Timeline of one squeeze-and-lift run (times in s from the settled state)."""

    def __init__(self, depth, lift, t_squeeze, t_hold, t_lift, t_hold_lift):
        self.depth, self.lift = depth, lift
        self.t1 = t_squeeze
        self.t2 = self.t1 + t_hold
        self.t3 = self.t2 + t_lift
        self.t_end = self.t3 + t_hold_lift
        self.t_squeeze, self.t_lift = t_squeeze, t_lift

    def desired(self, t):
        """[q_lift, q_f1, q_f2, v_lift, v_f1, v_f2]."""
        s, ds = smoothstep(t / self.t1)
        q_f, v_f = self.depth * s, self.depth * ds / self.t1
        if t > self.t1:
            v_f = 0.0
        u, du = smoothstep((t - self.t2) / self.t_lift)
        q_l, v_l = self.lift * u, self.lift * du / self.t_lift
        if t < self.t2 or t > self.t3:
            v_l = 0.0
        return [q_l, q_f, q_f, v_l, v_f, v_f]


def build(args, sg, mesh_path, fingers=None, plan=None):
    """A plant with the orange and the table, plus the fingers when `fingers` is given
    (list of (centre, direction)). Returns (diagram, plant, body_id, scene_graph)."""
    import numpy as np
    from pydrake.geometry import (AddContactMaterial, Box, GeometryInstance, Mesh,
                                  ProximityProperties, Sphere)
    from pydrake.math import RigidTransform
    from pydrake.multibody.fem import DeformableBodyConfig, MaterialModel
    from pydrake.multibody.plant import (AddMultibodyPlant, CoulombFriction,
                                         MultibodyPlantConfig)
    from pydrake.multibody.tree import (FixedOffsetFrame, PdControllerGains, PrismaticJoint,
                                        SpatialInertia)
    from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

    builder = DiagramBuilder()
    cfg = MultibodyPlantConfig(time_step=args.dt,
                               discrete_contact_approximation=args.approximation)
    plant, scene_graph = AddMultibodyPlant(cfg, builder)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G])
    mu = sg["mu_finger"]

    def rigid_props(mu_):
        p = ProximityProperties()
        AddContactMaterial(properties=p, friction=CoulombFriction(mu_, mu_))
        p.AddProperty("hydroelastic", "resolution_hint", args.rigid_resolution)
        p.AddProperty("hydroelastic", "hydroelastic_modulus", args.rigid_modulus)
        return p

    # Table: a box whose top face is z = 0.
    t = args.table_thickness
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([0, 0, -t / 2]),
                                    Box(0.4, 0.4, t), "table", rigid_props(sg["mu_table"]))

    instance = None
    if fingers is not None:
        instance = plant.AddModelInstance("fingers")
        carriage = plant.AddRigidBody("carriage", instance,
                                      SpatialInertia.SolidBoxWithMass(0.5, 0.02, 0.02, 0.02))
        lift = plant.AddJoint(PrismaticJoint("lift", plant.world_frame(), carriage.body_frame(),
                                             [0.0, 0.0, 1.0]))
        joints = [lift]
        for i, (centre, direction) in enumerate(fingers):
            body = plant.AddRigidBody(f"finger{i + 1}", instance,
                                      SpatialInertia.SolidSphereWithMass(0.05, sg["radius"]))
            frame = plant.AddFrame(FixedOffsetFrame(f"finger{i + 1}_origin",
                                                    carriage.body_frame(),
                                                    RigidTransform(list(centre))))
            joints.append(plant.AddJoint(PrismaticJoint(f"squeeze{i + 1}", frame,
                                                        body.body_frame(), list(direction))))
            plant.RegisterCollisionGeometry(body, RigidTransform(), Sphere(sg["radius"]),
                                            f"finger{i + 1}", rigid_props(mu))
        for j in joints:
            act = plant.AddJointActuator(f"{j.name()}_actuator", j)
            act.set_controller_gains(PdControllerGains(p=args.kp, d=args.kd))

    # The orange.
    config = DeformableBodyConfig()
    config.set_youngs_modulus(sg["young"])
    config.set_poissons_ratio(sg["poisson"])
    config.set_mass_density(sg["density"])
    config.set_stiffness_damping_coefficient(args.stiffness_damping)
    config.set_mass_damping_coefficient(args.mass_damping)
    config.set_material_model(getattr(MaterialModel, {
        "linear": "kLinear", "linear_corotated": "kLinearCorotated",
        "corotated": "kCorotated", "neohookean": "kNeoHookean"}[args.material]))
    geom = GeometryInstance(RigidTransform(), Mesh(mesh_path), "orange")
    props = ProximityProperties()
    AddContactMaterial(properties=props, friction=CoulombFriction(mu, mu))
    geom.set_proximity_properties(props)
    body_id = plant.mutable_deformable_model().RegisterDeformableBody(
        geometry_instance=geom, config=config, resolution_hint=1.0)
    plant.Finalize()

    if fingers is not None:
        class Desired(LeafSystem):
            def __init__(self):
                super().__init__()
                self.DeclareVectorOutputPort("x_d", BasicVector(6), self.calc)

            def calc(self, context, out):
                out.SetFromVector(plan.desired(context.get_time()))

        des = builder.AddSystem(Desired())
        builder.Connect(des.get_output_port(), plant.get_desired_state_input_port(instance))
    diagram = builder.Build()
    return diagram, plant, body_id, scene_graph


def orange_stats(q, tets, vol, bnd):
    """Centre of mass (volume-weighted tet centroids), lowest node z, of positions q (3 x N)."""
    import numpy as np

    p = q.T
    cent = p[tets].mean(axis=1)
    com = (cent * vol[:, None]).sum(axis=0) / vol.sum()
    return com, p[bnd, 2].min()


def settle(args, sg, mesh_path, tets, vol, bnd):
    from pydrake.systems.analysis import Simulator
    import numpy as np

    t0 = time.perf_counter()
    diagram, plant, body_id, _ = build(args, sg, mesh_path)
    sim = Simulator(diagram)
    sim.Initialize()
    sim.AdvanceTo(args.t_settle)
    ctx = plant.GetMyContextFromRoot(sim.get_context())
    dm = plant.deformable_model()
    q = dm.GetPositions(ctx, body_id).copy()
    v = dm.GetVelocities(ctx, body_id).copy()
    wall = time.perf_counter() - t0
    com, zmin = orange_stats(q, tets, vol, bnd)
    return dict(q=q, v=v, wall=wall, com=com, zmin=zmin, vmax=float(np.abs(v).max()))


def place_fingers(p, com, R, clearance, tilt_deg):
    """Fingertip centres on the horizontal x axis through the centre of mass, `clearance` clear
    of the nearest of the points p (boundary nodes: softgrasp's rule; or samples of the boundary
    triangles: Drake's contact surface), and their squeeze directions."""
    import numpy as np

    th = np.radians(tilt_deg)
    fingers = []
    for sgn in (-1.0, 1.0):  # finger 1 on -x pushing +x, finger 2 on +x pushing -x
        axis = np.array([sgn, 0.0, 0.0])
        lo, hi = 0.0, 1.0  # distance from the centre of mass along the axis
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            c = com + mid * axis
            if np.linalg.norm(p - c, axis=1).min() > R + clearance:
                hi = mid
            else:
                lo = mid
        c = com + hi * axis
        d = np.array([-sgn * np.cos(th), 0.0, -np.sin(th)])
        fingers.append((c, d))
    return fingers


def run_depth(args, sg, mesh_path, settled, fingers, depth, tets, vol, bnd):
    import numpy as np
    from pydrake.systems.analysis import Simulator

    plan = Plan(depth, args.lift, args.t_squeeze, args.t_hold, args.t_lift, args.t_hold_lift)
    t0 = time.perf_counter()
    diagram, plant, body_id, scene_graph = build(args, sg, mesh_path, fingers, plan)
    sim = Simulator(diagram)
    ctx = plant.GetMyContextFromRoot(sim.get_mutable_context())
    plant.deformable_model().SetPositionsAndVelocities(ctx, body_id, settled["q"], settled["v"])
    sim.Initialize()
    t_build = time.perf_counter() - t0
    dm = plant.deformable_model()
    com0, zmin0 = orange_stats(dm.GetPositions(ctx, body_id), tets, vol, bnd)

    sim.AdvanceTo(plan.t2)
    q_sq = dm.GetPositions(ctx, body_id)
    com_sq, _ = orange_stats(q_sq, tets, vol, bnd)
    forces = finger_forces(plant, scene_graph.model_inspector(), ctx, fingers)
    qj_sq = plant.GetPositions(ctx).tolist()
    sim.AdvanceTo(plan.t_end)
    wall = time.perf_counter() - t0
    q = dm.GetPositions(ctx, body_id)
    com, zmin = orange_stats(q, tets, vol, bnd)
    qj = plant.GetPositions(ctx).tolist()
    rise = com[2] - com_sq[2]
    ok = bool(np.isfinite(q).all() and zmin > 0.8 * args.lift and rise > 0.8 * args.lift)
    return dict(depth=depth, success=ok, wall_s=wall, build_s=t_build,
                sim_time_s=plan.t_end, steps=int(round(plan.t_end / args.dt)),
                com_rise=float(rise), zmin_end=float(zmin), zmin_start=float(zmin0),
                carriage_rise=float(qj[0]), finger_travel_at_hold=qj_sq[1:3],
                squeeze_forces_at_hold=forces)


def finger_forces(plant, inspector, ctx, fingers):
    """Force of the orange on each fingertip along its squeeze direction, N (sum over the
    deformable contact surfaces of that finger's geometry)."""
    import numpy as np

    res = plant.get_contact_results_output_port().Eval(ctx)
    out = [0.0, 0.0]
    for k in range(res.num_deformable_contacts()):
        info = res.deformable_contact_info(k)
        # F_Ac_W: force on A (the orange) at the contact centroid; B is the rigid geometry.
        f_on_orange = np.asarray(info.F_Ac_W().translational())
        name = inspector.GetName(info.id_B())
        for i in range(2):
            if name.endswith(f"finger{i + 1}"):
                out[i] += float(f_on_orange @ fingers[i][1])
    return out


def drake_version():
    try:
        from importlib.metadata import version

        return version("drake")
    except Exception:
        return "unknown"


def fmt_depth(d):
    return "—" if d is None else f"{d * 1e3:.1f} mm"


def main():
    ensure_venv(VENV, ["drake", "numpy"], "pydrake.multibody.plant, numpy")
    import numpy as np

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--softgrasp", default=os.path.join(REPO, "target", "release", "softgrasp"))
    ap.add_argument("--quick", action="store_true",
                    help="smoke check: only softgrasp's depth and one step below it")
    ap.add_argument("--json", default=os.path.join(REPO, "out", "drake_pickup.json"))
    ap.add_argument("--workdir", default=None, help="keep the mesh and JSON files here")
    ap.add_argument("--depths", default=None, help="explicit depths, m, comma-separated")
    ap.add_argument("--min-depth", type=float, default=None, help="first depth [one step]")
    ap.add_argument("--max-depth", type=float, default=None,
                    help="last depth [softgrasp's travel cap, 0.35 x half-width]")
    ap.add_argument("--tilt", type=float, default=0.0,
                    help="downward tilt of the Drake squeeze, deg [0: horizontal]")
    ap.add_argument("--lift", type=float, default=0.02, help="lift height, m")
    ap.add_argument("--dt", type=float, default=2e-3, help="Drake time step, s")
    ap.add_argument("--approximation", default="sap", choices=["sap", "lagged", "similar"])
    ap.add_argument("--material", default="linear",
                    choices=["linear", "linear_corotated", "corotated", "neohookean"])
    ap.add_argument("--stiffness-damping", type=float, default=0.01, help="Rayleigh beta, s")
    ap.add_argument("--mass-damping", type=float, default=0.0, help="Rayleigh alpha, 1/s")
    ap.add_argument("--t-settle", type=float, default=1.0)
    ap.add_argument("--t-squeeze", type=float, default=0.5)
    ap.add_argument("--t-hold", type=float, default=0.3)
    ap.add_argument("--t-lift", type=float, default=1.0)
    ap.add_argument("--t-hold-lift", type=float, default=0.5)
    ap.add_argument("--kp", type=float, default=1e6, help="finger PD stiffness, N/m")
    ap.add_argument("--kd", type=float, default=2e3, help="finger PD damping, N s/m")
    ap.add_argument("--rigid-modulus", type=float, default=1e8,
                    help="hydroelastic modulus of table and fingertips, Pa")
    ap.add_argument("--rigid-resolution", type=float, default=1e-3,
                    help="tessellation of the rigid geometries, m")
    ap.add_argument("--table-thickness", type=float, default=0.05)
    ap.add_argument("--clearance", type=float, default=None,
                    help="finger placement gap, m [1e-4 R, softgrasp's]")
    ap.add_argument("--placement", default="surface", choices=["surface", "node"],
                    help="clearance measured to the boundary triangles or to the nodes")
    ap.add_argument("--repeat", type=int, default=3, help="softgrasp timing repetitions")
    args = ap.parse_args()

    exe = os.path.abspath(args.softgrasp)
    workdir = args.workdir or tempfile.mkdtemp(prefix="drake_pickup_")
    os.makedirs(workdir, exist_ok=True)
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())

    # 1. softgrasp: the reference run (timed `repeat` times), the material it reports.
    runs = [run_softgrasp(exe, workdir, [], "default") for _ in range(args.repeat)]
    sgj = runs[0][0]
    r = sgj["results"]
    walls = sorted(w for _, w in runs)
    inner = sorted(d["timing"]["time_s"] for d, _ in runs)
    sg = dict(young=r["material"]["youngs_modulus"], poisson=r["material"]["poisson_ratio"],
              density=r["material"]["density"], mu_finger=r["mu"][0], mu_table=r["mu"][1],
              radius=r["radius"], weight=r["weight"], step=sgj["inputs"]["step"],
              tilt=sgj["inputs"]["tilt"])
    softgrasp = dict(tilt=sg["tilt"], success=r["success"], squeeze_depth=r["squeeze_depth"],
                     wall_s=walls, time_s=inner, mesh=r["mesh"][:2],
                     squeeze_forces=[lt["squeeze_forces"] for lt in r["lift_tests"]][-1])
    softgrasp_tilt = None
    if abs(args.tilt - sg["tilt"]) > 1e-12:
        st = [run_softgrasp(exe, workdir, ["--tilt", str(args.tilt)], "tilt")
              for _ in range(args.repeat)]
        rt = st[0][0]["results"]
        softgrasp_tilt = dict(tilt=args.tilt, success=rt["success"],
                              squeeze_depth=rt["squeeze_depth"],
                              wall_s=sorted(w for _, w in st),
                              time_s=sorted(d["timing"]["time_s"] for d, _ in st),
                              squeeze_forces=[lt["squeeze_forces"]
                                              for lt in rt["lift_tests"]][-1])

    # 2. The mesh: softgrasp's preset, rotated onto softgrasp's resting facet, base on z = 0.
    vtu = os.path.join(workdir, "orange.vtu")
    subprocess.run([exe, "mesh", "--object", "orange", "-q", "-o", vtu], check=True)
    pts, tets = read_vtu(vtu)
    rot = np.array(r["rest_facet"]["rotation"]) if r["rest_facet"]["rotated"] else np.eye(3)
    tets, vol = orient_tets(pts, tets)
    com_ref = (pts[tets].mean(axis=1) * vol[:, None]).sum(axis=0) / vol.sum()
    pts = (pts - com_ref) @ rot.T + com_ref
    faces = boundary_faces(tets)
    bnd = np.unique(faces)
    pts[:, 2] -= pts[bnd, 2].min() - 2e-4  # dropped from 0.2 mm
    extent = pts.max(axis=0) - pts.min(axis=0)
    if extent.max() > 1.0 or extent.max() < 1e-3:
        raise RuntimeError(f"mesh extent {extent} m: not metres?")
    mesh_path = os.path.join(workdir, "orange.vtk")
    write_vtk_legacy(mesh_path, pts, tets)
    half_width = 0.5 * extent[0]
    max_depth = args.max_depth if args.max_depth is not None else 0.35 * half_width

    # 3. Drake: settle once, place, scan depths.
    print(f"drake {drake_version()}: orange {len(pts)} nodes, {len(tets)} tets; "
          f"E {sg['young']:.4g} Pa, nu {sg['poisson']}, rho {sg['density']:.6g} kg/m3, "
          f"mu {sg['mu_finger']}, R {sg['radius']} m; dt {args.dt} s, {args.approximation}, "
          f"{args.material}", flush=True)
    settled = settle(args, sg, mesh_path, tets, vol, bnd)
    print(f"settle: {args.t_settle} s simulated in {settled['wall']:.1f} s wall; centre of mass "
          f"z {settled['com'][2]:.5f} m, lowest node {settled['zmin'] * 1e3:.3f} mm, "
          f"max node speed {settled['vmax']:.2e} m/s", flush=True)
    # Placement: Drake's contact is between the fingertip and the boundary *triangles*; a
    # sphere placed clear of the nodes only (softgrasp's node-to-sphere rule) already cuts into
    # the facets (by up to their sagitta), so by default the gap is to the surface.
    if args.clearance is None:
        args.clearance = 1e-4 * sg["radius"]
    by_node = place_fingers(settled["q"].T[bnd], settled["com"], sg["radius"], args.clearance,
                            args.tilt)
    by_surface = place_fingers(surface_samples(settled["q"], faces), settled["com"],
                               sg["radius"], args.clearance, args.tilt)
    fingers = by_surface if args.placement == "surface" else by_node
    offsets = [float(np.linalg.norm(a[0] - b[0])) for a, b in zip(by_node, by_surface)]
    print(f"placement ({args.placement}): node-rule centres are {offsets[0] * 1e3:.3f} / "
          f"{offsets[1] * 1e3:.3f} mm closer than the surface-rule centres", flush=True)
    step = sg["step"]
    if args.depths:
        depths = [float(x) for x in args.depths.split(",")]
    elif args.quick:
        depths = [max(step, r["squeeze_depth"] - step), r["squeeze_depth"]]
    else:
        first = args.min_depth if args.min_depth is not None else step
        n = int(np.floor((max_depth - first) / step + 1e-9)) + 1
        depths = [first + k * step for k in range(n)]

    scan = []
    minimal = None
    for d in depths:
        res = run_depth(args, sg, mesh_path, settled, fingers, d, tets, vol, bnd)
        scan.append(res)
        print(f"  depth {d * 1e3:5.2f} mm: {'LIFTED' if res['success'] else 'not lifted'}; "
              f"squeeze force {res['squeeze_forces_at_hold'][0]:.3f} / "
              f"{res['squeeze_forces_at_hold'][1]:.3f} N, centre of mass rise "
              f"{res['com_rise'] * 1e3:.2f} mm of {args.lift * 1e3:.0f}, lowest node "
              f"{res['zmin_end'] * 1e3:.2f} mm; {res['wall_s']:.1f} s wall "
              f"({res['steps']} steps, build {res['build_s']:.2f} s)", flush=True)
        if res["success"] and not args.quick and not args.depths:
            minimal = d
            break
    if args.quick or args.depths:
        passed = [s["depth"] for s in scan if s["success"]]
        minimal = min(passed) if passed else None
    runs_to_min = [s for s in scan if minimal is None or s["depth"] <= minimal + 1e-12]
    time_to_min = settled["wall"] + sum(s["wall_s"] for s in runs_to_min)
    run_walls = [s["wall_s"] for s in scan]
    drake = dict(version=drake_version(), minimal_depth=minimal,
                 scan_complete=not args.quick and not args.depths,
                 settle_wall_s=settled["wall"], time_to_minimal_s=time_to_min
                 if minimal is not None else None, total_wall_s=settled["wall"] +
                 sum(s["wall_s"] for s in scan), run_wall_median_s=statistics.median(run_walls),
                 mesh=[len(pts), len(tets)], placement_node_vs_surface_m=offsets,
                 fingers=[[c.tolist(), dd.tolist()]
                                                      for c, dd in fingers],
                 settled=dict(com=settled["com"].tolist(), zmin=float(settled["zmin"]),
                              vmax=settled["vmax"]),
                 scan=scan)

    # 4. Table and JSON.
    def row(name, a, b):
        print(f"| {name:<38} | {a:<26} | {b:<26} |")

    sgm = statistics.median(softgrasp["wall_s"])
    print()
    print(f"| {'':<38} | {'softgrasp ' + softgrasp_version(sgj):<26} | "
          f"{'Drake ' + drake['version']:<26} |")
    print(f"|{'-' * 40}|{'-' * 28}|{'-' * 28}|")
    row("squeeze tilt", f"{sg['tilt']:g}°" + (f" (and {args.tilt:g}°)" if softgrasp_tilt else ""),
        f"{args.tilt:g}°")
    sgd = fmt_depth(softgrasp["squeeze_depth"])
    if softgrasp_tilt:
        sgd += f" ({fmt_depth(softgrasp_tilt['squeeze_depth'])} at {args.tilt:g}°)"
    row("minimal squeeze depth (0.5 mm steps)", sgd,
        fmt_depth(minimal) + ("" if drake["scan_complete"] else " (partial scan)"))
    row("time to find it (wall)", f"{sgm:.3f} s (one pickup)",
        "—" if minimal is None else f"{time_to_min:.1f} s (settle + {len(runs_to_min)} runs)")
    row("one squeeze-and-lift run (wall)", f"{sgm:.3f} s",
        f"{drake['run_wall_median_s']:.1f} s (median)")
    row("mesh (nodes / tets)", f"{softgrasp['mesh'][0]} / {softgrasp['mesh'][1]}",
        f"{len(pts)} / {len(tets)}")
    out = dict(schema="drake_pickup/1", started_utc=started,
               finished_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               host=dict(cpus=os.cpu_count(), load_avg=os.getloadavg()),
               command=" ".join([os.path.relpath(sys.argv[0], REPO)] + sys.argv[1:]),
               inputs=dict(sg, **{k: v for k, v in vars(args).items() if k != "softgrasp"}),
               softgrasp=softgrasp, softgrasp_tilt=softgrasp_tilt, drake=drake)
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    tmp = args.json + ".tmp"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=1)
    os.replace(tmp, args.json)
    print(f"\nwrote {args.json}")


def softgrasp_version(d):
    return d.get("softgrasp_version", "")


if __name__ == "__main__":
    main()
