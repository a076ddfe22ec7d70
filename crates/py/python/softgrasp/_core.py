"""Meshes, bodies, results and the solver entry points (imported into ``softgrasp``).

Units are SI throughout: metres, newtons, pascals, kilograms, joules. The table is the plane
z = 0 and gravity is 9.8 m/s² along −z.
"""
from __future__ import annotations

import copy
import inspect
import json
import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import SolverError

PathLike = Union[str, "os.PathLike[str]"]

__all__ = [
    "Material",
    "Mesh",
    "Body",
    "preset",
    "presets",
    "load_body",
    "StaticResult",
    "RestShapeResult",
    "PickupResult",
    "Squeeze2dResult",
    "static_solve",
    "rest_shape",
    "pickup",
    "pickup_many",
    "squeeze2d",
    "SolverError",
]


# --------------------------------------------------------------------------- helpers


def _check_finite(value: Any, key: str) -> None:
    """Raises ValueError naming the key of the first NaN or infinite number in ``value``."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{key} = {value}: must be a finite number")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{key}.{k}" if key else str(k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite(v, f"{key}[{i}]")


def _to_json(settings: Dict[str, Any]) -> str:
    _check_finite(settings, "")
    return json.dumps(settings)


def _plain(value: Any) -> Any:
    """numpy scalars and arrays to plain Python numbers and lists (for JSON)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def _drop_none(d: Dict[str, Any]) -> Dict[str, Any]:
    return {k: _plain(v) for k, v in d.items() if v is not None}


def _vec3(b: bytes) -> np.ndarray:
    return np.frombuffer(b, dtype=np.float64).reshape(-1, 3).copy()


def _tets(b: bytes) -> np.ndarray:
    return np.frombuffer(b, dtype=np.int64).reshape(-1, 4).copy()


# --------------------------------------------------------------------------- meshes


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material.

    Attributes:
        youngs_modulus: Young's modulus E, Pa (> 0).
        poisson_ratio: Poisson's ratio ν (−1 < ν < 0.5).
        density: density ρ, kg/m³ (> 0).
    """

    youngs_modulus: float = 2.5e5
    poisson_ratio: float = 0.3
    density: float = 1000.0

    def to_dict(self) -> Dict[str, float]:
        """The material as the JSON object the CLI writes."""
        return {
            "youngs_modulus": float(self.youngs_modulus),
            "poisson_ratio": float(self.poisson_ratio),
            "density": float(self.density),
        }


class Mesh:
    """A validated tetrahedral mesh (metres).

    Attributes:
        nodes: ``(n, 3)`` float64 array of node positions, m.
        tets: ``(m, 4)`` int64 array of node indices (0-based), positively oriented.
        name: a label used in messages.

    Construction validates: indices in range, finite coordinates, no degenerate element,
    a closed manifold boundary. Inverted tets are reoriented and unreferenced nodes dropped
    (so ``nodes`` may be shorter than what was given). Bad input raises ``ValueError``
    naming the element.
    """

    __slots__ = ("nodes", "tets", "name")

    def __init__(self, nodes: Any, tets: Any, name: str = "mesh") -> None:
        body = Body._from_arrays(nodes, tets, name, {})
        self.nodes: np.ndarray = body.mesh.nodes
        self.tets: np.ndarray = body.mesh.tets
        self.name: str = name

    @classmethod
    def _raw(cls, nodes: np.ndarray, tets: np.ndarray, name: str) -> "Mesh":
        m = cls.__new__(cls)
        m.nodes, m.tets, m.name = nodes, tets, name
        return m

    @classmethod
    def from_file(
        cls,
        path: PathLike,
        *,
        edge: Optional[float] = None,
        units: Optional[str] = None,
        scale: Optional[float] = None,
    ) -> "Mesh":
        """Reads a volume mesh (.msh, .vtk, .vtu, .mesh, .node) or tetrahedralizes a closed
        surface (.stl, .obj, .ply) at ``edge`` metres (default: an eighth of the smallest
        bounding-box side). ``units``: "mm", "cm" or "m" (default m); ``scale``: a factor
        applied after ``units`` (default 1)."""
        return load_body(mesh=path, edge=edge, units=units, scale=scale).mesh

    @classmethod
    def from_meshio(cls, mesh: Any, name: str = "meshio") -> "Mesh":
        """A mesh from a ``meshio.Mesh``: its points and its ``tetra`` cells (other cell
        types are ignored; a mesh without tetrahedra is a ``ValueError``)."""
        tets = [c.data for c in mesh.cells if c.type == "tetra"]
        if not tets:
            raise ValueError(f"{name}: the meshio mesh has no tetra cells")
        return cls(np.asarray(mesh.points, dtype=np.float64), np.concatenate(tets), name)

    @property
    def num_nodes(self) -> int:
        """Number of nodes."""
        return int(self.nodes.shape[0])

    @property
    def num_tets(self) -> int:
        """Number of tetrahedra."""
        return int(self.tets.shape[0])

    def volume(self) -> float:
        """Total volume, m³."""
        p = self.nodes[self.tets]
        d = np.einsum(
            "ij,ij->i", p[:, 1] - p[:, 0], np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])
        )
        return float(d.sum() / 6.0)

    def to_meshio(
        self,
        point_data: Optional[Dict[str, Any]] = None,
        cell_data: Optional[Dict[str, Any]] = None,
        displacement: Optional[np.ndarray] = None,
    ) -> Any:
        """This mesh as a ``meshio.Mesh`` (needs ``pip install meshio``). ``displacement``
        (``(n, 3)``, m) moves the points; ``point_data`` / ``cell_data`` are per-node /
        per-tet arrays."""
        import meshio  # optional dependency

        pts = self.nodes if displacement is None else self.nodes + displacement
        cd = {k: [np.asarray(v)] for k, v in (cell_data or {}).items()}
        return meshio.Mesh(
            pts, [("tetra", self.tets)], point_data=dict(point_data or {}), cell_data=cd
        )

    def _wire(self) -> Tuple[str, bytes, bytes]:
        return (
            self.name,
            np.ascontiguousarray(self.nodes, dtype=np.float64).tobytes(),
            np.ascontiguousarray(self.tets, dtype=np.int64).tobytes(),
        )

    def __repr__(self) -> str:
        return f"Mesh({self.name!r}, {self.num_nodes} nodes, {self.num_tets} tets)"


@dataclass(frozen=True)
class Body:
    """A mesh with its material: what every solver takes.

    Attributes:
        name: the preset's or file's name.
        mesh: the validated mesh.
        material: E, ν, ρ.
        friction: the preset's object–finger friction μ (None for a file or arrays).
    """

    name: str
    mesh: Mesh
    material: Material
    friction: Optional[float] = None

    @staticmethod
    def _from_tuple(t: Tuple[str, bytes, bytes, str, Optional[float]]) -> "Body":
        name, nodes, tets, material, friction = t
        mesh = Mesh._raw(_vec3(nodes), _tets(tets), name)
        return Body(name, mesh, Material(**json.loads(material)), friction)

    @staticmethod
    def _from_arrays(nodes: Any, tets: Any, name: str, spec: Dict[str, Any]) -> "Body":
        x = np.asarray(nodes, dtype=np.float64)
        t = np.asarray(tets)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"{name}: nodes must have shape (n, 3), got {x.shape}")
        if t.ndim != 2 or t.shape[1] != 4:
            raise ValueError(f"{name}: tets must have shape (m, 4), got {t.shape}")
        if not np.issubdtype(t.dtype, np.integer):
            raise ValueError(f"{name}: tets must be integers, got {t.dtype}")
        return Body._from_tuple(
            _native.body_from_arrays(
                name,
                np.ascontiguousarray(x).tobytes(),
                np.ascontiguousarray(t, dtype=np.int64).tobytes(),
                _to_json(spec),
            )
        )

    def with_material(
        self,
        young: Optional[float] = None,
        poisson: Optional[float] = None,
        density: Optional[float] = None,
    ) -> "Body":
        """A copy with some material parameters replaced (Pa, –, kg/m³)."""
        m = self.material
        return Body(
            self.name,
            self.mesh,
            Material(
                m.youngs_modulus if young is None else young,
                m.poisson_ratio if poisson is None else poisson,
                m.density if density is None else density,
            ),
            self.friction,
        )


def presets() -> List[Dict[str, Any]]:
    """The Table 2.1 objects: name, material and object–finger friction μ of each."""
    return json.loads(_native.presets())


def load_body(
    object: Optional[str] = None,
    mesh: Optional[PathLike] = None,
    *,
    edge: Optional[float] = None,
    young: Optional[float] = None,
    poisson: Optional[float] = None,
    density: Optional[float] = None,
    weight: Optional[float] = None,
    units: Optional[str] = None,
    scale: Optional[float] = None,
) -> Body:
    """A body as the CLI's ``--object`` / ``--mesh`` flags build it.

    Args:
        object: a Table 2.1 preset: "tomato", "orange", "steamed-bun", "football".
        mesh: a mesh file or a closed surface file (exclusive with ``object``).
        edge: edge length of a generated mesh, m [the preset's; a surface: 1/8 of its
            smallest bounding-box side].
        young: Young's modulus, Pa [the preset's; 2.5e5 for a file].
        poisson: Poisson's ratio [the preset's; 0.3 for a file].
        density: kg/m³ [the preset's; 1000 for a file] (exclusive with ``weight``).
        weight: total weight, N (sets the density).
        units: "mm", "cm" or "m" for a file's coordinates [m].
        scale: factor on a file's coordinates after ``units`` [1].
    """
    spec = _drop_none(
        dict(
            object=object,
            mesh=mesh,
            edge=edge,
            young=young,
            poisson=poisson,
            density=density,
            weight=weight,
            units=units,
            scale=scale,
        )
    )
    return Body._from_tuple(_native.load_body(_to_json(spec)))


def preset(name: str, edge: Optional[float] = None) -> Body:
    """A Table 2.1 preset meshed at ``edge`` metres [the preset's default], resting on z = 0."""
    return load_body(object=name, edge=edge)


# --------------------------------------------------------------------------- results


class _Result:
    """A result: attribute access to the fields of :meth:`to_dict` (numbers, strings,
    lists), with the fields listed in ``_arrays`` as numpy arrays."""

    _arrays: Tuple[str, ...] = ()

    def __init__(self, results: Dict[str, Any]) -> None:
        self._d = results

    def to_dict(self) -> Dict[str, Any]:
        """The result as a JSON-compatible dict — equal to the ``results`` object of the
        CLI's ``--json`` file for the same input."""
        return copy.deepcopy(self._d)

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            v = self._d[key]
        except KeyError:
            raise AttributeError(
                f"{type(self).__name__} has no field {key!r}; fields: {', '.join(self._d)}"
            ) from None
        if key in self._arrays and v is not None:
            return np.asarray(v, dtype=np.float64)
        return v

    def __dir__(self) -> Iterable[str]:
        return list(super().__dir__()) + list(self._d)

    def __repr__(self) -> str:
        keys = ", ".join(list(self._d)[:6])
        return f"{type(self).__name__}({keys}, …)"


class StaticResult(_Result):
    """A linear static solve (``static_solve``).

    Arrays: ``displacement`` and ``reactions`` ``(n, 3)`` (m, N), ``von_mises`` ``(m,)``
    (Pa, per tet). Scalars as in the CLI's ``static --json`` results: ``max_displacement``
    (m), ``max_von_mises`` (Pa), ``strain_energy`` and ``load_work`` (J),
    ``equilibrium_residual``, ``num_fixed_nodes``, ``linear_solver``, ``support``,
    ``linearity``, ``beyond_linear_elasticity``, …
    """

    _arrays = ("total_load", "reaction_total", "max_displacement_vector")

    def __init__(
        self,
        results: Dict[str, Any],
        mesh: Mesh,
        displacement: np.ndarray,
        reactions: np.ndarray,
        von_mises: np.ndarray,
    ) -> None:
        super().__init__(results)
        self.mesh = mesh
        self.displacement = displacement
        self.reactions = reactions
        self.von_mises = von_mises

    def to_meshio(self) -> Any:
        """The deformed mesh with displacement, reaction and von Mises fields."""
        return self.mesh.to_meshio(
            point_data={"displacement": self.displacement, "reaction": self.reactions},
            cell_data={"von_mises": self.von_mises},
            displacement=self.displacement,
        )


class RestShapeResult(_Result):
    """A gravity-free shape recovery (``rest_shape``).

    Arrays: ``rest_nodes`` ``(n, 3)`` (the recovered shape, m) and ``delta`` ``(n, 3)`` (its
    offset from the observed shape, m). Fields: ``status`` (``{"kind": "converged"}``, ``{"kind": "max-iterations"}``, …),
    ``iterations``, ``delta_norm``, ``verification`` (the forward check), ``history``,
    ``linear_solver``, ``fixed_nodes``, …
    """

    def __init__(
        self, results: Dict[str, Any], mesh: Mesh, rest_nodes: np.ndarray, delta: np.ndarray
    ) -> None:
        super().__init__(results)
        self.mesh = mesh
        self.rest_nodes = rest_nodes
        self.delta = delta

    @property
    def converged(self) -> bool:
        """Whether the iteration converged and passed the forward check."""
        return self._d["status"]["kind"] == "converged"

    def rest_mesh(self) -> Mesh:
        """The recovered gravity-free mesh."""
        return Mesh._raw(self.rest_nodes, self.mesh.tets, self.mesh.name + " (rest)")


@dataclass(frozen=True)
class Snapshot:
    """The pickup's state after a stage.

    Attributes:
        label: "settled", "squeeze 3", "lifted", …
        depth: finger travel, m.
        displacement: ``(n, 3)`` node displacement, m.
        mode: ``(n,)`` contact mode per node: 0 free / not a candidate, 1 stick, 2 slip.
        force: ``(n, 3)`` contact force per node, N.
        finger_centers: ``(2, 3)`` fingertip centres, m.
    """

    label: str
    depth: float
    displacement: np.ndarray
    mode: np.ndarray
    force: np.ndarray
    finger_centers: np.ndarray


class PickupResult(_Result):
    """A pickup (``pickup``): the fields of the CLI's ``pickup --json`` results.

    Main fields: ``success`` (bool), ``reason`` (None, or a dict whose ``"reason"`` is
    ``no_force_closure`` / ``depth_limit`` / ``unsupported`` / ``slipped_during_lift`` /
    ``solver_breakdown``), ``squeeze_depth`` (m), ``finger_forces`` ``(2, 3)`` (N), ``work``
    (J), ``liftable_weight`` ``(k, 2)`` (depth m, weight N), ``lift_tests`` (one dict per
    squeeze step), ``contact_nodes`` (finger1 / finger2 / table / sliding node lists),
    ``events``, ``invariants``, ``peak_von_mises`` (Pa), ``strain_energy`` (J), ``weight``
    (N), ``rest_facet``, ``rigid``.

    Also: ``inputs`` (the settings echoed, defaults filled in), ``timing`` (s), ``time_s``,
    ``mesh`` (the mesh the pickup ran on: rotated onto its resting facet), ``snapshots``.
    """

    _arrays = ("finger_forces", "liftable_weight", "axis", "directions")

    def __init__(self, envelope: Dict[str, Any], mesh: Mesh, snapshots: List[Snapshot]) -> None:
        super().__init__(envelope["results"])
        self.inputs: Dict[str, Any] = envelope["inputs"]
        self.timing: Dict[str, float] = envelope["timing"]
        self.mesh = mesh
        self.snapshots = snapshots

    @property
    def reason_name(self) -> Optional[str]:
        """The failure's name (None on success)."""
        r = self._d.get("reason")
        return None if r is None else r["reason"]

    @property
    def time_s(self) -> float:
        """Wall-clock time of the pickup, s (setup included)."""
        return float(self.timing["time_s"])

    def to_meshio(self, snapshot: int = -1) -> Any:
        """The deformed mesh at a snapshot (default: the last, after the lift) with
        displacement, contact mode and contact force per node (needs meshio)."""
        if not self.snapshots:
            raise ValueError("no snapshots: run the pickup with keep_states=True")
        s = self.snapshots[snapshot]
        return self.mesh.to_meshio(
            point_data={
                "displacement": s.displacement,
                "mode": s.mode,
                "contact_force": s.force,
            },
            displacement=s.displacement,
        )


class Squeeze2dResult(_Result):
    """A planar squeeze (``squeeze2d``): the fields of the CLI's ``squeeze2d --json``
    results — ``object``, ``mode``, ``approach`` (m), ``run`` (events, snapshots with contact
    segments, rigid component, ``held``), ``pure`` / ``stable`` / ``third_force`` searches."""

    def __init__(self, envelope: Dict[str, Any]) -> None:
        super().__init__(envelope["results"])
        self.inputs: Dict[str, Any] = envelope["inputs"]
        self.timing: Dict[str, float] = envelope["timing"]


# --------------------------------------------------------------------------- solvers


def _body_of(
    body: Union[Body, Mesh, str, None], object: Optional[str], mesh: Optional[PathLike]
) -> Body:
    if body is None:
        return load_body(object=object, mesh=mesh)
    if object is not None or mesh is not None:
        raise ValueError("give either body or object / mesh, not both")
    if isinstance(body, Body):
        return body
    if isinstance(body, Mesh):
        return Body(body.name, body, Material())
    if isinstance(body, str):
        return preset(body)
    raise ValueError(f"body: expected a Body, a Mesh or a preset name, got {type(body).__name__}")


def static_solve(
    body: Union[Body, Mesh, str, None] = None,
    *,
    object: Optional[str] = None,
    mesh: Optional[PathLike] = None,
    fixed_nodes: Optional[Sequence[int]] = None,
    loads: Optional[Sequence[Tuple[int, Sequence[float]]]] = None,
    gravity: bool = True,
    g: float = 9.8,
    solver: str = "auto",
    cg_tol: Optional[float] = None,
    cg_max_iter: Optional[int] = None,
) -> StaticResult:
    """Linear static solve K u = G + F of a body under its weight and nodal loads.

    Args:
        body: a :class:`Body`, a :class:`Mesh` (default material) or a preset name; or give
            ``object`` / ``mesh`` as in :func:`load_body`.
        fixed_nodes: nodes clamped in all three directions [the default support of
            ``softgrasp static``: a patch of the base, raised until it holds every rigid
            motion; echoed as ``support``].
        loads: ``[(node, (fx, fy, fz)), …]`` nodal forces, N [none].
        gravity: apply the weight [True]; ``g``: its acceleration, m/s² [9.8], along −z.
        solver: "auto" (direct below 50 000 free dofs, else CG with multigrid), "direct" or
            "cg" ["auto"].
        cg_tol: CG path: relative residual to stop at, in (0, 1) [1e-10].
        cg_max_iter: CG path: most iterations before ``SolverError`` [1000].

    Raises:
        ValueError: bad input (message as the CLI's). SolverError: a CG solve that did not
        converge.
    """
    b = _body_of(body, object, mesh)
    name, nodes, tets = b.mesh._wire()
    opts = dict(
        fixed_nodes=None if fixed_nodes is None else [int(i) for i in fixed_nodes],
        gravity=bool(gravity),
        g=float(g),
        loads=[[int(n), [float(v) for v in f]] for n, f in (loads or [])],
        solver=solver,
        cg_tol=cg_tol,
        cg_max_iter=cg_max_iter,
    )
    res, u, r, vm = _native.static_solve(
        b.name, nodes, tets, _to_json(b.material.to_dict()), _to_json(opts)
    )
    return StaticResult(json.loads(res), b.mesh, _vec3(u), _vec3(r), np.frombuffer(vm).copy())


def rest_shape(
    body: Union[Body, Mesh, str, None] = None,
    *,
    object: Optional[str] = None,
    mesh: Optional[PathLike] = None,
    fixed_nodes: Optional[Sequence[int]] = None,
    solver: str = "newton",
    linear_solver: str = "auto",
    tol: Optional[float] = None,
    max_iterations: Optional[int] = None,
    **settings: Any,
) -> RestShapeResult:
    """The gravity-free shape of a body observed sagged under gravity (SPEC §4).

    Args:
        body: the observed (sagged) body; or ``object`` / ``mesh`` as in :func:`load_body`.
        fixed_nodes: the nodes resting on the table [the default base patch].
        solver: "newton" or "fixed-point" ["newton"].
        linear_solver: "auto" (direct below 50 000 free dofs, else CG), "direct" or "cg"
            ["auto"].
        tol: absolute stopping tolerance on the step, m [1e-6].
        max_iterations: [200].
        **settings: any other key of ``RestShapeSettings`` (docs/restshape.md), e.g.
            ``damping``, ``rel_tol``, ``verify_tol``, ``analysis``.
    """
    b = _body_of(body, object, mesh)
    _, nodes, tets = b.mesh._wire()
    s = _drop_none(
        dict(solver=solver, linear_solver=linear_solver, tol=tol, max_iterations=max_iterations)
    )
    s.update(_drop_none(settings))
    res, rest, delta = _native.rest_shape(
        nodes,
        tets,
        _to_json(b.material.to_dict()),
        None if fixed_nodes is None else [int(i) for i in fixed_nodes],
        _to_json(s),
    )
    return RestShapeResult(json.loads(res), b.mesh, _vec3(rest), _vec3(delta))


_BODY_KEYS = ("object", "edge", "young", "poisson", "density", "weight", "units", "scale")


def _pickup_settings(
    kwargs: Dict[str, Any],
) -> Tuple[Dict[str, Any], Optional[Tuple[str, bytes, bytes]]]:
    """Keyword arguments of :func:`pickup` to (PickupSettings JSON object, array mesh)."""
    kw = dict(kwargs)
    scenario = kw.pop("scenario", None)
    settings: Dict[str, Any] = {}
    if scenario is not None:
        with open(scenario, encoding="utf-8") as f:
            settings = json.loads(_native.scenario_to_json("pickup", f.read()))
        settings = {k: v for k, v in settings.items() if v is not None}
        settings["body"] = {k: v for k, v in settings.get("body", {}).items() if v is not None}
    body = settings.setdefault("body", {})
    array_mesh = None
    m = kw.pop("mesh", None)
    if m is not None and kw.get("object") is not None:
        raise ValueError("give either a mesh file or a built-in object, not both")
    if isinstance(m, Body):
        body.pop("object", None)
        body.pop("mesh", None)
        array_mesh = m.mesh._wire()
        mat = m.material
        body.setdefault("young", mat.youngs_modulus)
        body.setdefault("poisson", mat.poisson_ratio)
        if "weight" not in body and kw.get("weight") is None:
            body.setdefault("density", mat.density)
        if m.friction is not None and kw.get("mu") is None:
            settings.setdefault("mu", m.friction)
    elif isinstance(m, Mesh):
        body.pop("object", None)
        body.pop("mesh", None)
        array_mesh = m._wire()
    elif m is not None:
        body.pop("object", None)
        body["mesh"] = os.fspath(m)
    for k in _BODY_KEYS:
        v = kw.pop(k, None)
        if v is not None:
            if k == "object":
                body.pop("mesh", None)
            if k == "density":
                body.pop("weight", None)
            if k == "weight":
                body.pop("density", None)
            body[k] = v
    for k, v in kw.items():
        if v is not None:
            if k == "rest_facet":
                settings.pop("orientation", None)
            if k == "orientation":
                settings.pop("rest_facet", None)
            settings[k] = v
    return _plain(settings), array_mesh


def _pickup_result(t: Tuple[str, bytes, bytes, list]) -> PickupResult:
    env, nodes, tets, snaps = t
    mesh = Mesh._raw(_vec3(nodes), _tets(tets), "")
    res = PickupResult(
        json.loads(env),
        mesh,
        [
            Snapshot(
                label,
                depth,
                _vec3(u),
                np.frombuffer(mode).copy(),
                _vec3(force),
                np.asarray(centres, dtype=np.float64),
            )
            for label, depth, u, mode, force, centres in snaps
        ],
    )
    res.mesh.name = res.object
    return res


def _print_progress(stage: str, depth: float, cap: float, liftable: float) -> None:
    print(
        f"\rpickup: {stage:<12s} depth {1e3 * depth:6.2f} / {1e3 * cap:.2f} mm, "
        f"liftable {liftable:.4f} N",
        end="",
        file=sys.stderr,
        flush=True,
    )


def pickup(
    object: Optional[str] = None,
    *,
    mesh: Union[PathLike, Mesh, Body, None] = None,
    scenario: Optional[PathLike] = None,
    edge: Optional[float] = None,
    young: Optional[float] = None,
    poisson: Optional[float] = None,
    density: Optional[float] = None,
    weight: Optional[float] = None,
    units: Optional[str] = None,
    scale: Optional[float] = None,
    mu: Optional[float] = None,
    mu_finger: Optional[float] = None,
    mu_table: Optional[float] = None,
    radius: Optional[float] = None,
    height: Optional[float] = None,
    axis: Optional[float] = None,
    tilt: Optional[float] = None,
    step: Optional[float] = None,
    max_depth: Optional[float] = None,
    max_strain: Optional[float] = None,
    strain_measure: Optional[str] = None,
    lift_height: Optional[float] = None,
    clearance: Optional[float] = None,
    rest_facet: Optional[int] = None,
    orientation: Optional[Sequence[float]] = None,
    lift_test_factor: Optional[float] = None,
    candidate_margin: Optional[float] = None,
    rest_shape: Optional[bool] = None,
    refine: Optional[int] = None,
    max_reruns: Optional[int] = None,
    margins: Optional[bool] = None,
    margin_cap: Optional[float] = None,
    margin_slip: Optional[float] = None,
    engine: Optional[Dict[str, Any]] = None,
    keep_states: bool = True,
    raise_on_breakdown: bool = True,
    progress: Union[bool, Callable[[str, float, float, float], None], None] = None,
) -> PickupResult:
    """Picks up a soft object with two hemispherical fingertips (thesis Algorithm 2, SPEC §9):
    rest it on its most stable facet, check force closure, settle, place the fingers, squeeze
    in steps with a lift test after each, lift when one passes.

    Every argument left ``None`` takes the default of ``softgrasp pickup`` (in brackets);
    the semantics are those of its flags and scenario keys (docs/commands/pickup.md).

    Args:
        object: "tomato", "orange", "steamed-bun" or "football" [tomato].
        mesh: a mesh or surface file, a :class:`Mesh` or a :class:`Body` instead.
        scenario: a TOML scenario file; the other arguments override its keys.
        edge: generated mesh edge, m [the preset's]. young (Pa), poisson, density (kg/m³),
            weight (N): material [the preset's; a file: 2.5e5, 0.3, 1000].
        units, scale: of a mesh file's coordinates ["m", 1].
        mu: finger and table friction [the preset's μ; 0.5 for a file]; mu_finger,
            mu_table: each alone [mu].
        radius: fingertip radius, m [0.01].
        height: grip height above the table, m [the settled centre of mass].
        axis: grip azimuth, degrees from +x [across the narrowest width].
        tilt: downward tilt of the squeeze, degrees [10].
        step: squeeze step per finger, m [5e-4].
        max_depth: largest finger travel, m [0.35 × the half-width along the axis].
        max_strain: strain limit [0.2], measured as strain_measure says ["fingertip" or
            "element"].
        lift_height: m [0.005]. clearance: fingertip gap at placement, m [1e-4 R].
        rest_facet: stability rank of the resting facet [keep a resting body, else 0];
            orientation: rest on the facet whose normal is nearest to this direction.
        lift_test_factor [1], candidate_margin (m) [0.3 R + 2 mean boundary edges],
            rest_shape: recover the gravity-free shape first [False], refine: levels of
            local refinement under the fingertips [0], max_reruns [3].
        margins: grasp margins after the lift (``result.margins``: extra body force along
            ±x, ±y, ±z in object weights, twist about the grip axis in N·m) [True];
            margin_cap: their ramps' cap, object weights [5]; margin_slip: slip that ends
            a margin test, m [0.05 R].
        engine: contact-engine settings (docs/contact.md) [defaults].
        keep_states: keep a snapshot after every stage (``snapshots``, ``to_meshio``) [True].
        raise_on_breakdown: raise :class:`SolverError` (with ``.result``) when the engine
            breaks down, instead of returning the result whose reason is
            ``solver_breakdown`` [True].
        progress: called after every stage as ``progress(stage, depth, cap, liftable)``
            (stage name, finger travel and its cap in m, the last liftable weight in N);
            ``True`` prints a one-line progress report to stderr; an exception it raises
            stops the pickup [None: silent].

    Returns:
        The result; ``success`` False with a physical ``reason`` is an outcome, not an error.

    Raises:
        ValueError: bad input, naming the key. SolverError: a numerical breakdown.
        KeyboardInterrupt: Ctrl-C (checked after every stage).
    """
    kw = {k: v for k, v in locals().items() if k not in ("raise_on_breakdown", "progress")}
    settings, array_mesh = _pickup_settings(kw)
    cb = _print_progress if progress is True else (progress or None)
    res = _pickup_result(_native.pickup(_to_json(settings), array_mesh, cb))
    if progress is True:
        print(file=sys.stderr)
    if raise_on_breakdown and res.reason_name == "solver_breakdown":
        err = SolverError(f"pickup of {res.object}: numerical breakdown: {res.reason}")
        err.result = res  # type: ignore[attr-defined]
        raise err
    return res


_PICKUP_ARGS = set(inspect.signature(pickup).parameters) - {"progress"}


def pickup_many(
    settings: Sequence[Dict[str, Any]],
    threads: Optional[int] = None,
    errors: str = "raise",
) -> List[Union[PickupResult, Exception]]:
    """Runs many pickups in parallel, in-process (rayon), with the GIL released.

    Args:
        settings: one dict of :func:`pickup` keyword arguments per pickup.
        threads: worker threads [one per core].
        errors: what a pickup that fails to run (an unreadable mesh file, …) does: "raise" —
            raise the first such error after all have run — or "return" — put the exception
            (ValueError / SolverError) in the list in its place ["raise"]. Every item's
            settings are checked before any pickup starts: a bad key or value raises
            ValueError naming the item, whatever ``errors`` says. A solver breakdown inside a
            pickup is a result (reason ``solver_breakdown``), not an error.

    Returns:
        The results, in the order of ``settings``; each equals ``pickup(**item)``.
    """
    if errors not in ("raise", "return"):
        raise ValueError(f"errors = {errors!r}: expected 'raise' or 'return'")
    items = []
    for i, kw in enumerate(settings):
        bad = set(kw) - _PICKUP_ARGS
        if bad:
            raise ValueError(f"pickup_many item {i}: unknown argument(s) {sorted(bad)}")
        s, m = _pickup_settings({k: v for k, v in kw.items() if k != "raise_on_breakdown"})
        s.setdefault("keep_states", True)
        items.append((_to_json(s), m))
    out: List[Union[PickupResult, Exception]] = []
    for res, msg, kind in _native.pickup_many(items, threads):
        if res is not None:
            out.append(_pickup_result(res))
        else:
            e: Exception = SolverError(msg) if kind == "solver" else ValueError(msg)
            if errors == "raise":
                raise e
            out.append(e)
    return out


def squeeze2d(scenario: Optional[PathLike] = None, **settings: Any) -> Squeeze2dResult:
    """The planar soft squeeze (thesis §2.2.2): two flat or round fingers squeeze a
    plane-stress body; events, contact segments, the rigid component; pure and stable
    squeezes; the least-work resistance of a third force.

    Keyword arguments are the keys of a ``squeeze2d`` scenario (docs/commands/squeeze2d.md),
    each with the CLI's default: ``example`` ["disc"], ``shape``, ``mesh``, ``edge`` (m),
    ``young`` (Pa) [1e5], ``poisson`` [0.3], ``thickness`` (m) [0.01], ``mu`` [0.3],
    ``finger`` ["flat" | "round"], ``finger_size`` (m), ``axis`` (degrees) [0],
    ``contacts``, ``squeeze`` (m), ``mode`` ["given" | "pure" | "stable"], ``direction``,
    ``third_force`` (``{"point": [x, y], "force": [fx, fy]}``), ``engine``.

    Raises:
        ValueError: bad input. SolverError: a numerical breakdown.
    """
    s: Dict[str, Any] = {}
    if scenario is not None:
        with open(scenario, encoding="utf-8") as f:
            s = json.loads(_native.scenario_to_json("squeeze2d", f.read()))
        s = {k: v for k, v in s.items() if v is not None}
    s.update(_drop_none(settings))
    return Squeeze2dResult(json.loads(_native.squeeze2d(_to_json(s))))
