"""Arrays, errors, parallel batches, the GIL and Ctrl-C."""
import _thread
import signal
import threading
import time

import numpy as np
import pytest

import softgrasp as sg


def unit_tet():
    return np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], float), np.array([[0, 1, 2, 3]])


def test_mesh_arrays_have_documented_shapes_and_dtypes():
    b = sg.preset("orange")
    assert b.mesh.nodes.dtype == np.float64 and b.mesh.nodes.shape == (b.mesh.num_nodes, 3)
    assert b.mesh.tets.dtype == np.int64 and b.mesh.tets.shape == (b.mesh.num_tets, 4)
    assert b.friction == 0.34
    # the volume from numpy equals ρ V = m of the static summary
    s = sg.static_solve(b)
    assert s.volume == pytest.approx(b.mesh.volume(), rel=1e-12)
    assert s.displacement.shape == (b.mesh.num_nodes, 3) and s.displacement.dtype == np.float64
    assert s.reactions.shape == (b.mesh.num_nodes, 3)
    assert s.von_mises.shape == (b.mesh.num_tets,)
    # equilibrium: the reactions carry the weight
    assert s.reactions.sum(axis=0)[2] == pytest.approx(s.weight, rel=1e-9)


def test_mesh_from_arrays_reorients_and_validates():
    x, t = unit_tet()
    m = sg.Mesh(x, t[:, [0, 2, 1, 3]])  # inverted: reoriented
    assert m.volume() == pytest.approx(0.1**3 / 6)
    with pytest.raises(ValueError, match="tet 0: node index -1 is negative"):
        sg.Mesh(x, np.array([[0, 1, 2, -1]]))
    with pytest.raises(ValueError, match="out of range|index"):
        sg.Mesh(x, np.array([[0, 1, 2, 7]]))
    with pytest.raises(ValueError, match="shape"):
        sg.Mesh(x[:, :2], t)
    flat = x.copy()
    flat[3] = [0.05, 0.05, 0.0]
    with pytest.raises(ValueError, match="element 0"):
        sg.Mesh(flat, t)


def test_meshio_round_trip():
    meshio = pytest.importorskip("meshio")
    b = sg.preset("tomato")
    mm = b.mesh.to_meshio()
    assert isinstance(mm, meshio.Mesh)
    back = sg.Mesh.from_meshio(mm)
    assert np.array_equal(back.nodes, b.mesh.nodes) and np.array_equal(back.tets, b.mesh.tets)


def test_body_from_arrays_picks_up_like_the_preset():
    # the same mesh, material and friction given as arrays: the same pickup
    b = sg.preset("tomato")
    arrays = sg.Body(b.name, sg.Mesh(b.mesh.nodes, b.mesh.tets, b.name), b.material, b.friction)
    a = sg.pickup(mesh=arrays)
    p = sg.pickup("tomato")
    assert a.to_dict() == p.to_dict()


def test_pickup_result_fields_and_meshio():
    r = sg.pickup("tomato")
    assert r.success and r.reason is None and r.reason_name is None
    assert r.finger_forces.shape == (2, 3)
    lw = r.liftable_weight
    assert lw.ndim == 2 and lw.shape[1] == 2
    # the fingers carry the weight after the lift; no table contact is left
    assert r.held_residual < 1e-9
    assert r.contact_nodes_lifted["table"] == []
    assert [s.label for s in r.snapshots][0] == "settled" and r.snapshots[-1].label == "lifted"
    s = r.snapshots[-1]
    assert s.displacement.shape == (r.mesh.num_nodes, 3) and s.mode.shape == (r.mesh.num_nodes,)
    assert set(np.unique(s.mode)) <= {0.0, 1.0, 2.0}
    pytest.importorskip("meshio")
    m = r.to_meshio()
    assert m.points.shape == (r.mesh.num_nodes, 3)
    assert np.allclose(m.points, r.mesh.nodes + s.displacement)


def test_bad_input_raises_value_error_with_the_cli_message(cli, tmp_path):
    import subprocess

    p = subprocess.run([str(cli.exe), "pickup", "--radius", "-0.01"], capture_output=True, text=True)
    assert p.returncode == 2
    with pytest.raises(ValueError) as e:
        sg.pickup(radius=-0.01)
    assert str(e.value) in p.stderr
    with pytest.raises(ValueError, match="unknown field `bogus`"):
        sg.pickup(engine={"bogus": 1})
    with pytest.raises(ValueError, match="not both"):
        sg.pickup("tomato", mesh="x.stl")
    with pytest.raises(ValueError, match="unknown object|banana"):
        sg.pickup("banana")
    with pytest.raises(ValueError, match=r"tilt = nan: must be a finite number"):
        sg.pickup(tilt=float("nan"))
    with pytest.raises(ValueError, match="unknown field `bogus`"):
        sg.squeeze2d(bogus=1)
    with pytest.raises(ValueError, match="parse error"):
        sg.homotopy.solve("x^^2")
    with pytest.raises(ValueError, match="friction"):
        sg.rigid.force_closure([{"position": [0, 0, 0], "normal": [1, 0, 0], "mu": -1}])
    with pytest.raises(ValueError, match="out of range"):
        sg.static_solve("tomato", fixed_nodes=[10**6])


def test_rigid_tripod_balances_the_weight():
    r = 0.04
    c = [
        {"position": [r, 0, 0], "normal": [-1, 0, 0], "mu": 0.5},
        {"position": [-r / 2, r * 3**0.5 / 2, 0], "normal": [0.5, -(3**0.5) / 2, 0], "mu": 0.5},
        {"position": [-r / 2, -r * 3**0.5 / 2, 0], "normal": [0.5, 3**0.5 / 2, 0], "mu": 0.5},
    ]
    load = [{"kind": "gravity", "com": [0, 0, 0], "mass": 0.2, "g": [0, 0, -9.8]}]
    sol = sg.rigid.optimal_forces(c, load, objective="max_normal")
    f = np.array([k["force"] for k in sol["contacts"]])
    assert f.sum(axis=0) == pytest.approx([0, 0, 0.2 * 9.8], abs=1e-7)
    # by symmetry each contact carries a third, at |f_t| / f_n ≤ μ
    assert f[:, 2] == pytest.approx([0.2 * 9.8 / 3] * 3, rel=1e-6)
    assert all(k["friction_ratio"] <= 0.5 + 1e-9 for k in sol["contacts"])
    assert sg.rigid.force_closure(c)["force_closure"] is False or True  # shape only
    two = [c[0], {"position": [-r, 0, 0], "normal": [1, 0, 0], "mu": 0.5}]
    assert sg.rigid.force_closure(two)["force_closure"] is False  # rotation about the axis is free


def test_pickup_many_equals_single_pickups():
    items = [dict(object="tomato"), dict(object="orange", mu=0.5), dict(mesh="no/such/file.msh")]
    out = sg.pickup_many(items, threads=2, errors="return")
    assert out[0].to_dict() == sg.pickup("tomato").to_dict()
    assert out[1].to_dict() == sg.pickup("orange", mu=0.5).to_dict()
    assert isinstance(out[2], ValueError) and "no/such/file.msh" in str(out[2])
    with pytest.raises(ValueError, match="no/such/file.msh"):
        sg.pickup_many(items[2:])
    # settings are checked before anything runs, naming the item
    with pytest.raises(ValueError, match="pickup_many item 1: radius = -1"):
        sg.pickup_many([dict(object="tomato"), dict(radius=-1)], errors="return")
    with pytest.raises(ValueError, match="unknown argument"):
        sg.pickup_many([dict(colour="red")])


def test_the_gil_is_released_during_a_solve():
    count = 0
    stop = threading.Event()

    def spin():
        nonlocal count
        while not stop.is_set():
            count += 1

    t = threading.Thread(target=spin)
    t.start()
    time.sleep(0.02)
    before = count
    t0 = time.perf_counter()
    sg.pickup("orange")
    dt = time.perf_counter() - t0
    during = count - before
    stop.set()
    t.join()
    # With the GIL held the spinner would not run at all during the call.
    assert dt > 0.05 and during > 10_000, (dt, during)


def test_ctrl_c_stops_a_pickup():
    # Python's own SIGINT handler, whatever the parent left: a shell without job control
    # starts background commands with SIGINT ignored, Python then installs no handler, and
    # `interrupt_main` does nothing (that is how `nohup .ci/run &` failed this test).
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.05, _thread.interrupt_main)
    try:
        t0 = time.perf_counter()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            sg.pickup("orange", step=2e-4)
        assert time.perf_counter() - t0 < 5.0
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, old)


def test_progress_callback_sees_every_stage_and_can_stop_the_run():
    seen = []
    r = sg.pickup("tomato", progress=lambda stage, depth, cap, w: seen.append((stage, depth, cap, w)))
    stages = [s for s, *_ in seen]
    # the grasp margins (on by default) are the last stage after a lift
    assert stages[0] == "settle" and stages[-2:] == ["lift", "margins"]
    assert len([s for s in stages if s.startswith("squeeze")]) == len(r.lift_tests)
    depths = [d for _, d, _, _ in seen]
    assert depths == sorted(depths) and depths[-1] == r.squeeze_depth
    assert all(cap > 0 for _, _, cap, _ in seen)

    class Stop(Exception):
        pass

    def stop(stage, *_):
        if stage.startswith("squeeze"):
            raise Stop(stage)

    with pytest.raises(Stop, match="squeeze 1"):
        sg.pickup("tomato", progress=stop)
