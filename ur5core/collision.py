"""Self, floor and obstacle distances of the UR5 (Pinocchio ``GeometryModel`` + coal).

**Geometry.** Each of the seven links (URDF ``base_link`` ... ``wrist_3_link``; link i is
rigid with DH frame i) is the convex hull of UR's collision mesh for that link, as shipped
by example-robot-data (``ur_description/meshes/ur5/collision/*.stl``, from ROS-Industrial's
``universal_robot``). The hull vertices, expressed in DH frame i, were computed once and
ship in ``data/ur5_collision_hulls.npz`` (see ``data/README.md``). Hulls rather than the
meshes because coal's GJK/EPA on a convex shape is several times faster than a triangle-BVH
query, and it gives a signed (penetration) distance where a mesh only says "touching".
Consequences:

* against the floor a hull is *exact*: the lowest point of a mesh is one of its hull's
  vertices;
* between links (and against boxes) a hull is *conservative*: its distance is at most the
  mesh's, and a hull can overlap where the meshes do not. Over 1000 uniformly random
  configurations two pairs show it: base / upper arm overlap in 35 % (the meshes in 5 %) and
  forearm / wrist 2 in 27 % (the meshes in 4 %); the other pairs agree to within 1-5 %.

**Placement** is by our kinematics: the Pinocchio model that :mod:`ur5core.dynamics` builds
from the DH table of :class:`UR5Params` (never the URDF's chain), hull i fixed in DH frame i
(its pose is ``ur5core.kinematics.frames(q)[i]``; the tests check this to 1e-12). Doing the
forward kinematics inside ``pin.computeDistances`` keeps a configuration to one C++ call.
Other ``UR5Params`` move the same UR5 hulls with their own frames (lengths are not scaled).

**Pairs.** Link pairs that share a joint (base/shoulder, shoulder/upper arm, ...) always
touch at the joint and are excluded, and so is wrist 1 / wrist 3 (they cannot touch); the 14
other link pairs are checked, the floor against every link but the base (which stands on
it), each box against every link. No tool: the flange is bare.

**Environment.** ``Environment(floor_z=0.0, boxes=())``: the floor is the plane
``z = floor_z`` of the base frame, solid below; the default ``0.0`` is the base's mounting
plane (the bottom face of ``base_link``, the origin of DH frame 0); ``floor_z=None`` removes
it. Note that the UR zero pose ``q = 0`` hangs the wrist below the mounting plane
(flange at ``z = d1 - d5 = -5.5 mm``): it is free of self-collision but not of the floor.

**Signed distance.** ``min_distance`` is the smallest pair distance [m]; it is negative when
shapes overlap (coal's EPA penetration depth of the hulls). ``colliding`` means some pair is
closer than ``margin`` (0 by default: overlapping). GJK/EPA run to 1e-10, so a value
depends on the configuration only (to about 1e-11 m), not on what was checked before.

**Speed.** Bounding capsules prune the pairs: only the pairs that can be the closest (or
closer than ``margin``) are computed on the hulls, see :mod:`ur5core._collision_check`.
``min_distance``, ``closest``, ``witness``, ``colliding`` and ``pairs`` are exact;
``distances`` (every pair) is computed on first access.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._collision_check import Checker
from ._validation import as_joints
from .errors import InvalidParameterError
from .params import UR5Params, cached_per_params

__all__ = [
    "FLOOR",
    "LINK_NAMES",
    "Box",
    "Collision",
    "Environment",
    "collision",
    "link_hulls",
]

#: URDF link names; link i is rigid with DH frame i (0 = base ... 6 = flange).
LINK_NAMES = (
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)
FLOOR = "floor"
MAX_BOXES = 32
_HULLS = Path(__file__).resolve().parent / "data" / "ur5_collision_hulls.npz"


def _triple(value: Any, name: str, *, positive: bool = False) -> tuple[float, float, float]:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be 3 numbers, got {value!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)) or (positive and np.any(a <= 0)):
        kind = "positive finite" if positive else "finite"
        raise InvalidParameterError(f"{name} must be 3 {kind} numbers [m], got {value!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class Box:
    """A solid box obstacle (a table, a wall), in the base frame.

    Args:
        size: full edge lengths (x, y, z) in the box's own frame [m], all positive.
        center: position of the box's centre in the base frame [m].
        quaternion_wxyz: orientation of the box in the base frame (normalised here).
        name: label used in ``Collision.pairs`` (unique within an environment).
    """

    size: tuple[float, float, float]
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    name: str = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "size", _triple(self.size, "Box.size", positive=True))
        object.__setattr__(self, "center", _triple(self.center, "Box.center"))
        try:
            quat = np.asarray(self.quaternion_wxyz, dtype=np.float64)
        except (TypeError, ValueError):
            quat = np.zeros(0)
        norm = float(np.linalg.norm(quat)) if quat.shape == (4,) else 0.0
        if not np.isfinite(norm) or norm < 1e-9:
            raise InvalidParameterError(
                f"Box.quaternion_wxyz must be 4 finite numbers, not all zero; "
                f"got {self.quaternion_wxyz!r}"
            )
        object.__setattr__(self, "quaternion_wxyz", tuple(float(x) for x in quat / norm))
        if not isinstance(self.name, str) or not self.name:
            raise InvalidParameterError(f"Box.name must be a non-empty str, got {self.name!r}")

    def rotation(self) -> NDArray[np.float64]:
        """(3, 3) ``R_base_box``."""
        w, x, y, z = self.quaternion_wxyz
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )


@dataclass(frozen=True)
class Environment:
    """What the arm can hit besides itself: the floor and boxes (frozen, hashable).

    Args:
        floor_z: height of the floor plane ``z = floor_z`` in the base frame [m], solid below;
            ``0.0`` (default) is the base's mounting plane; ``None``: no floor.
        boxes: box obstacles, names unique and different from the link names and "floor".
    """

    floor_z: float | None = 0.0
    boxes: tuple[Box, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.floor_z is not None:
            try:
                z = float(self.floor_z)
            except (TypeError, ValueError):
                z = float("nan")
            if not np.isfinite(z):
                raise InvalidParameterError(
                    f"Environment.floor_z must be a finite number [m] or None, got {self.floor_z!r}"
                )
            object.__setattr__(self, "floor_z", z)
        try:
            boxes = tuple(self.boxes)
        except TypeError:
            raise InvalidParameterError(
                f"Environment.boxes must be a sequence of Box, got {self.boxes!r}"
            ) from None
        if not all(isinstance(b, Box) for b in boxes):
            raise InvalidParameterError(f"Environment.boxes must hold Box values, got {boxes!r}")
        if len(boxes) > MAX_BOXES:
            raise InvalidParameterError(
                f"at most {MAX_BOXES} boxes in an Environment, got {len(boxes)}"
            )
        names = [b.name for b in boxes]
        taken = set(LINK_NAMES) | {FLOOR}
        if len(set(names)) != len(names) or taken & set(names):
            raise InvalidParameterError(
                f"box names must be unique and not one of {sorted(taken)}; got {names}"
            )
        object.__setattr__(self, "boxes", boxes)

    @classmethod
    def from_dict(cls, spec: Any) -> Environment:
        """The environment of a :meth:`to_dict` view (``boxes`` entries: ``size`` and
        optionally ``center``, ``quaternion_wxyz``, ``name``)."""
        if not isinstance(spec, dict):
            raise InvalidParameterError(f"an environment must be a dict, got {spec!r}")
        unknown = sorted(set(spec) - {"floor_z", "boxes"})
        if unknown:
            raise InvalidParameterError(f"unknown environment field(s) {unknown}")
        boxes = []
        for b in spec.get("boxes") or ():
            extra = sorted(set(b) - {"size", "center", "quaternion_wxyz", "name"})
            if not isinstance(b, dict) or "size" not in b or extra:
                raise InvalidParameterError(
                    f"a box is a dict of size, center, quaternion_wxyz, name; got {b!r}"
                )
            boxes.append(Box(**b))
        return cls(floor_z=spec.get("floor_z", 0.0), boxes=tuple(boxes))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly view (the API's ``environment`` and a run's ``config``)."""
        return {
            "floor_z": self.floor_z,
            "boxes": [
                {
                    "name": b.name,
                    "size": list(b.size),
                    "center": list(b.center),
                    "quaternion_wxyz": list(b.quaternion_wxyz),
                }
                for b in self.boxes
            ],
        }


@dataclass(frozen=True, eq=False)  # arrays: __eq__ below compares them element-wise
class Collision:
    """Collision state of configurations ``q`` (..., 6) in an environment.

    Attributes:
        colliding: (...,) bool, some pair closer than ``margin`` (overlapping when 0).
        min_distance: (...,) smallest signed pair distance [m], negative when penetrating.
        closest: (...,) int index into ``pair_names`` of the pair achieving ``min_distance``.
        witness: (..., 2, 3) the closest points of that pair, on its first and on its second
            body, in the base frame [m] (inside the other body when penetrating).
        pair_names: the P checked pairs as (body, body) names (links, "floor", box names).
        margin: the clearance below which a pair counts as colliding [m].
        bounds: (..., P) per pair, its signed distance where it was computed (every pair
            closer than ``max(min_distance, margin)``, the floor pairs) and a lower bound of
            at least that elsewhere [m].
        distances: (..., P) signed distance of every checked pair [m], computed on first
            access (the pairs ``bounds`` only bounds cost one coal call each).

    Two results are equal when they are of the same check: the same kinematic geometry,
    environment, margin and configurations (batch shape included). Not their values: the
    same check repeated agrees to about 1e-11 m (GJK's tolerance, see the module docstring),
    not bit for bit. What ``distances`` is completed from (the geometry, a copy of the
    configurations, which link and box pairs ``bounds`` holds exactly) is kept as plain
    fields, so that a result pickles; its checker is looked up again (or rebuilt) on first
    access.
    """

    colliding: NDArray[np.bool_]
    min_distance: NDArray[np.float64]
    closest: NDArray[np.intp]
    witness: NDArray[np.float64]
    pair_names: tuple[tuple[str, str], ...]
    margin: float
    bounds: NDArray[np.float64]
    _params: UR5Params = field(repr=False, compare=False)
    _environment: Environment = field(repr=False, compare=False)
    _q: NDArray[np.float64] = field(repr=False, compare=False)  # (N, 6), owned (a copy)
    _computed: Any = field(repr=False, compare=False)  # flat (N, P) indices (list or array)

    __hash__ = None  # type: ignore[assignment]  # equal by value, and arrays are mutable

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Collision):
            return NotImplemented
        return (
            self.margin == other.margin
            and self.bounds.shape == other.bounds.shape
            and self._environment == other._environment
            and _geometry(self._params) == _geometry(other._params)
            and np.array_equal(self._q, other._q)
        )

    @cached_property
    def distances(self) -> NDArray[np.float64]:
        """Signed distance of every checked pair (..., P) [m]."""
        checker = _checker(self._params, self._environment)
        values = self.bounds.reshape(-1, len(self.pair_names))
        return checker.complete(self._q, values, self._computed).reshape(self.bounds.shape)

    @cached_property
    def pairs(self) -> Any:
        """The colliding pairs (deepest first), or the closest pair when none collides.

        A tuple of (name, name) for one configuration; nested lists of such tuples over the
        batch axes otherwise.
        """
        if self.closest.size == 0:  # an empty batch: nested empty lists of its shape
            return np.empty(self.closest.shape, dtype=object).tolist()
        out = [self.pairs_of(n) for n in range(max(self.closest.size, 1))]
        if self.closest.ndim == 0:
            return out[0]
        nested = np.empty(len(out), dtype=object)
        for n, item in enumerate(out):  # element by element: numpy must not unpack the tuples
            nested[n] = item
        return nested.reshape(self.closest.shape).tolist()

    def pairs_of(self, n: int) -> tuple[tuple[str, str], ...]:
        """``pairs`` of configuration ``n`` of the flattened batch (row-major)."""
        # Exact below the margin: every pair closer than the margin was computed.
        d = self.bounds.reshape(-1, len(self.pair_names))[n]
        hit = np.flatnonzero(d < self.margin)
        if hit.size:
            order = hit[np.argsort(d[hit], kind="stable")].tolist()
        else:
            order = [int(self.closest.reshape(-1)[n])]
        return tuple(self.pair_names[i] for i in order)


@lru_cache(maxsize=1)
def link_hulls() -> tuple[NDArray[np.float64], ...]:
    """The convex-hull vertices (n_i, 3) of link i in DH frame i [m], i = 0..6 (read once)."""
    with np.load(_HULLS) as data:
        return tuple(np.ascontiguousarray(data[name], dtype=np.float64) for name in LINK_NAMES)


@lru_cache(maxsize=1)
def floor_hull_vertices() -> NDArray[np.float64]:
    """The hulls of links 1..6 (those the floor can meet) as one padded (6, 3, n) array
    (:func:`~ur5core._collision_bounds.padded`), built once."""
    from ._collision_bounds import padded

    return padded(link_hulls()[1:])


def _convex(vertices: NDArray[np.float64]) -> Any:
    """A coal ``Convex`` of points that are already the vertices of their hull."""
    import coal
    from scipy.spatial import ConvexHull

    points = coal.StdVec_Vec3s()
    for p in vertices:
        points.append(p)
    triangles = coal.StdVec_Triangle()
    for a, b, c in ConvexHull(vertices).simplices:
        triangles.append(coal.Triangle(int(a), int(b), int(c)))
    return coal.Convex(points, triangles)


_DEFAULT = Environment()
# Wrist 1 and wrist 3 are kept apart by wrist 2 (only q5 moves them relative to each other;
# their meshes stay >= 13 mm apart for every q5, checked by the tests): always "closest" and
# never colliding, the pair would only mask the informative ones.
_NEVER = {(4, 6)}


_LINK_PAIRS = [(i, j) for i in range(7) for j in range(i + 2, 7) if (i, j) not in _NEVER]


@cached_per_params
def _geometry(params: UR5Params) -> tuple[float, ...]:
    """What a checker depends on: the kinematic parameters (the masses do not place links)."""
    return tuple(np.concatenate([params.a, params.d, params.alpha, params.theta_offset]).tolist())


# Checkers by (geometry, environment): runs with another payload or a scaled inertia (a study's
# members) share one, instead of rebuilding its hulls (~10 ms) for every new parameter object.
_CHECKERS: dict[tuple[tuple[float, ...], Environment], Checker] = {}

_last: list[Any] = [(None, None, None)]  # (params, environment, checker) of the last call


def _checker(params: UR5Params, environment: Environment) -> Checker:
    last_params, last_env, last = _last[0]
    if last_params is params and last_env is environment:  # hashing an Environment costs
        return last
    key = (_geometry(params), environment)
    checker = _CHECKERS.get(key)
    if checker is None:
        if len(_CHECKERS) >= 16:  # a few geometries and environments in use at a time
            _CHECKERS.clear()
        checker = _CHECKERS[key] = Checker(params, environment, _LINK_PAIRS)
    _last[0] = (params, environment, checker)
    return checker


def collision(
    params: UR5Params,
    q: ArrayLike,
    environment: Environment | None = None,
    margin: float = 0.0,
) -> Collision:
    """Self, floor and box distances of configurations ``q``.

    Args:
        q: (..., 6) joint angles [rad].
        environment: floor and boxes; ``None`` is ``Environment()`` (the floor at the
            mounting plane, no boxes).
        margin: clearance [m] below which a pair counts as colliding (finite; 0: overlap).

    Returns:
        :class:`Collision` with batch shape ``q.shape[:-1]``.
    """
    if not (  # the fast path of as_joints: a finite float64 (..., 6) array (one configuration:
        # a nan/inf sums so, and a Python sum of six floats costs a fifth of numpy's; a sum of
        # huge finite values overflows to inf and takes the checked path, which accepts them;
        # a batch: isfinite, which cannot overflow and warn)
        type(q) is np.ndarray
        and q.dtype == np.float64
        and q.shape[-1:] == (6,)
        and (math.isfinite(sum(q.tolist())) if q.ndim == 1 else bool(np.isfinite(q).all()))
    ):
        q = as_joints(q)
    if environment is None:
        environment = _DEFAULT
    elif not isinstance(environment, Environment):
        raise InvalidParameterError(
            f"environment must be an ur5core.collision.Environment or None, got {environment!r}"
        )
    try:
        margin = float(margin)
    except (TypeError, ValueError):
        margin = math.nan
    if not math.isfinite(margin):
        raise InvalidParameterError(f"margin must be a finite number [m], got {margin!r}")
    checker = _checker(params, environment)
    batch = q.shape[:-1]
    Q = q.reshape(-1, 6).copy()  # a copy: the caller may reuse q before ``distances``
    values, computed, closest, dmin, witness = checker.run(Q, margin)
    P = len(checker.pair_names)
    if batch:
        dmin = np.asarray(dmin, dtype=np.float64).reshape(batch)
        colliding, closest = dmin < margin, np.asarray(closest, dtype=np.intp).reshape(batch)
    else:  # one configuration: 0-d arrays of its Python values cost a third as much
        (d,), (k,) = dmin, closest
        dmin, colliding, closest = np.array(d), np.array(d < margin), np.array(k, dtype=np.intp)
    # The fields set directly: a frozen dataclass's __init__ sets each by object.__setattr__
    # (timed: 3.3 us against 0.8, a twentieth of a check); Collision has no __post_init__.
    result = object.__new__(Collision)
    result.__dict__.update(
        colliding=colliding,
        min_distance=dmin,
        closest=closest,
        witness=witness.reshape(batch + (2, 3)),
        pair_names=checker.pair_names,
        margin=margin,
        bounds=values.reshape(batch + (P,)),
        _params=params,
        _environment=environment,
        _q=Q,
        _computed=computed,
    )
    return result
