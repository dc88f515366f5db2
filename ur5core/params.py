"""UR5Params: the description of the arm (DH table, link inertias, limits).

Sources:
    * DH table, masses and centres of mass: Universal Robots' published DH parameters for the
      UR5 (CB series), as reproduced in Table 1 of the report in ``shared/seed``. The table is
      *standard* DH (``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``), although the
      report's text calls it modified.
    * Inertia tensors about the COM: the cylinder approximations of the ROS 2 UR description
      (``config/ur5/physical_parameters.yaml``) turned into DH frames. The report gives none.
      The older ROS 1 / example-robot-data URDF inertias are *not* used (wrist values there are
      about 100x too large).
    * Limits: UR5 data sheet: +-2 pi on every joint, 3.15 rad/s, 150 N m (joints 1-3) and
      28 N m (joints 4-6).

All arrays are float64 and read-only; ``UR5Params`` is frozen, compared and hashed by value.
Change values with :meth:`UR5Params.replace`, :meth:`UR5Params.with_payload` or
:meth:`UR5Params.scaled`, each of which returns a new, validated instance.
"""

from __future__ import annotations

import dataclasses
import functools
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidParameterError

__all__ = ["UR5Params", "default_params"]

_PI = np.pi

_DEFAULTS: dict[str, Any] = {
    "a": [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0],
    "d": [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823],
    "alpha": [_PI / 2, 0.0, 0.0, _PI / 2, -_PI / 2, 0.0],
    "theta_offset": [0.0] * 6,
    "masses": [3.7, 8.393, 2.33, 1.219, 1.219, 0.1879],
    "coms": [
        [0.0, -0.02561, 0.00193],
        [0.2125, 0.0, 0.11336],
        [0.15, 0.0, 0.0265],
        [0.0, -0.0018, 0.01634],
        [0.0, 0.0018, 0.01634],
        [0.0, 0.0, -0.001159],
    ],
    "inertias": [
        np.diag([0.0149724, 0.0104063, 0.0149724]),
        np.diag([0.0151074, 0.1338858, 0.1338858]),
        np.diag([0.004095, 0.0312168, 0.0312168]),
        np.diag([0.0020139, 0.0021942, 0.0020139]),
        np.diag([0.0018310, 0.0021942, 0.0018310]),
        np.diag([8.0625e-5, 8.0625e-5, 1.3212e-4]),
    ],
    "gravity": [0.0, 0.0, -9.81],
    "q_min": [-2 * _PI] * 6,
    "q_max": [2 * _PI] * 6,
    "dq_max": [3.15] * 6,
    "tau_max": [150.0, 150.0, 150.0, 28.0, 28.0, 28.0],
    "friction_viscous": [0.0] * 6,
    "friction_coulomb": [0.0] * 6,
    "armature": [0.0] * 6,
}

_SHAPES: dict[str, tuple[int, ...]] = {
    "a": (6,),
    "d": (6,),
    "alpha": (6,),
    "theta_offset": (6,),
    "masses": (6,),
    "coms": (6, 3),
    "inertias": (6, 3, 3),
    "gravity": (3,),
    "q_min": (6,),
    "q_max": (6,),
    "dq_max": (6,),
    "tau_max": (6,),
    "friction_viscous": (6,),
    "friction_coulomb": (6,),
    "armature": (6,),
}


def _default(name: str) -> Any:
    return field(default_factory=lambda: np.array(_DEFAULTS[name], dtype=np.float64))


def _frozen(x: ArrayLike, name: str, shape: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        a = np.array(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"UR5Params.{name} must be numeric, got {x!r}") from None
    if a.shape != shape:
        raise InvalidParameterError(f"UR5Params.{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidParameterError(f"UR5Params.{name} must be finite")
    a.setflags(write=False)
    view = a.view()  # a view of a read-only base cannot be made writeable again: the shared
    view.setflags(write=False)  # default_params() stays what every run compares with
    return view


def _shift_inertia(inertia: NDArray, mass: float, r: NDArray) -> NDArray:
    """Parallel-axis theorem: inertia about a point displaced by ``r`` from the COM."""
    return inertia + mass * (float(r @ r) * np.eye(3) - np.outer(r, r))


@dataclass(frozen=True, eq=False)
class UR5Params:
    """Kinematic and dynamic description of a UR5, SI units and radians.

    Attributes:
        a, d, alpha: standard DH parameters, each (6,) [m, m, rad].
        theta_offset: (6,) joint-angle offsets added to q before the DH transform [rad].
        masses: (6,) link masses [kg].
        coms: (6, 3) centre of mass of link i in DH frame i [m].
        inertias: (6, 3, 3) inertia tensor of link i about its COM, axes of DH frame i [kg m^2].
        gravity: (3,) gravity acceleration in the base frame [m/s^2].
        q_min, q_max: (6,) position limits [rad].
        dq_max: (6,) velocity limits [rad/s].
        tau_max: (6,) torque limits [N m].
        friction_viscous: (6,) viscous friction coefficients [N m s/rad] (zero by default).
        friction_coulomb: (6,) Coulomb friction torques [N m] (zero by default).
        armature: (6,) reflected motor inertia added to the diagonal of M [kg m^2]
            (zero by default, as in the report).
    """

    a: NDArray[np.float64] = _default("a")
    d: NDArray[np.float64] = _default("d")
    alpha: NDArray[np.float64] = _default("alpha")
    theta_offset: NDArray[np.float64] = _default("theta_offset")
    masses: NDArray[np.float64] = _default("masses")
    coms: NDArray[np.float64] = _default("coms")
    inertias: NDArray[np.float64] = _default("inertias")
    gravity: NDArray[np.float64] = _default("gravity")
    q_min: NDArray[np.float64] = _default("q_min")
    q_max: NDArray[np.float64] = _default("q_max")
    dq_max: NDArray[np.float64] = _default("dq_max")
    tau_max: NDArray[np.float64] = _default("tau_max")
    friction_viscous: NDArray[np.float64] = _default("friction_viscous")
    friction_coulomb: NDArray[np.float64] = _default("friction_coulomb")
    armature: NDArray[np.float64] = _default("armature")

    def __post_init__(self) -> None:
        for name, shape in _SHAPES.items():
            object.__setattr__(self, name, _frozen(getattr(self, name), name, shape))
        if np.any(self.masses <= 0):
            raise InvalidParameterError(f"UR5Params.masses must be positive, got {self.masses}")
        # All six links at once (every run builds a few of these); the first bad one named.
        inertias = self.inertias
        asym = np.abs(inertias - inertias.transpose(0, 2, 1)).max(axis=(1, 2)) > 1e-12
        evs = np.linalg.eigvalsh(inertias)
        # Physical consistency: positive principal moments obeying the triangle inequality.
        bad = asym | (evs[:, 0] <= 0) | (evs[:, 0] + evs[:, 1] < evs[:, 2] * (1 - 1e-9))
        if bad.any():
            i = int(np.argmax(bad))
            if asym[i]:
                raise InvalidParameterError(f"UR5Params.inertias[{i}] must be symmetric")
            raise InvalidParameterError(
                f"UR5Params.inertias[{i}] is not a physical inertia "
                f"(principal moments {evs[i]} must be positive and satisfy I1 + I2 >= I3)"
            )
        if np.any(self.q_min >= self.q_max):
            raise InvalidParameterError("UR5Params.q_min must be below q_max on every joint")
        for name in ("dq_max", "tau_max"):
            if np.any(getattr(self, name) <= 0):
                raise InvalidParameterError(f"UR5Params.{name} must be positive")
        for name in ("friction_viscous", "friction_coulomb", "armature"):
            if np.any(getattr(self, name) < 0):
                raise InvalidParameterError(f"UR5Params.{name} must be non-negative")

    # -- variants ---------------------------------------------------------------------------

    def replace(self, **changes: Any) -> UR5Params:
        """A copy with some fields changed (validated). Unknown names raise."""
        unknown = sorted(set(changes) - set(_SHAPES))
        if unknown:
            raise InvalidParameterError(
                f"unknown UR5Params field(s) {unknown}. Available: {sorted(_SHAPES)}"
            )
        return dataclasses.replace(self, **changes)

    def with_payload(
        self,
        mass: float,
        com: ArrayLike = (0.0, 0.0, 0.0),
        inertia: ArrayLike | None = None,
    ) -> UR5Params:
        """A rigid load fixed to the flange, merged into link 6.

        Args:
            mass: payload mass [kg], >= 0.
            com: (3,) payload centre of mass in the flange frame (DH frame 6) [m].
            inertia: (3, 3) payload inertia about its own COM [kg m^2]; a point mass if None.
        """
        try:
            m_p = float(mass)
        except (TypeError, ValueError):
            raise InvalidParameterError(f"payload mass must be a number, got {mass!r}") from None
        if not np.isfinite(m_p) or m_p < 0:
            raise InvalidParameterError(f"payload mass must be finite and >= 0, got {mass!r}")
        c_p = _frozen(com, "payload com", (3,))
        i_p = np.zeros((3, 3)) if inertia is None else _frozen(inertia, "payload inertia", (3, 3))
        if m_p == 0:
            return self
        m6, c6, i6 = self.masses[5], self.coms[5], self.inertias[5]
        m = m6 + m_p
        c = (m6 * c6 + m_p * c_p) / m
        i = _shift_inertia(i6, m6, c6 - c) + _shift_inertia(i_p, m_p, c_p - c)
        masses, coms, inertias = self.masses.copy(), self.coms.copy(), self.inertias.copy()
        masses[5], coms[5], inertias[5] = m, c, i
        return self.replace(masses=masses, coms=coms, inertias=inertias)

    def scaled(
        self,
        mass: ArrayLike = 1.0,
        com: ArrayLike = 1.0,
        inertia: ArrayLike = 1.0,
    ) -> UR5Params:
        """Relative parameter errors: masses, COM offsets and inertias multiplied by factors.

        Each factor is a scalar or a (6,) array (one per link), e.g. ``scaled(mass=1.1)`` is a
        model whose masses are all 10 % too large. Factors must be positive.
        """
        factors = {}
        for name, value in (("mass", mass), ("com", com), ("inertia", inertia)):
            try:
                f = np.broadcast_to(np.asarray(value, dtype=np.float64), (6,)).copy()
            except (TypeError, ValueError):
                raise InvalidParameterError(
                    f"scaled({name}=...) must be a number or 6 numbers (one per link), "
                    f"got {value!r}"
                ) from None
            if not np.all(np.isfinite(f)) or np.any(f <= 0):
                raise InvalidParameterError(f"scaled({name}=...) factors must be positive")
            factors[name] = f
        return self.replace(
            masses=self.masses * factors["mass"],
            coms=self.coms * factors["com"][:, None],
            inertias=self.inertias * factors["inertia"][:, None, None],
        )

    # -- views ------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Plain nested lists, for JSON."""
        return {name: getattr(self, name).tolist() for name in _SHAPES}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> UR5Params:
        """Inverse of :meth:`to_dict`; missing fields take their defaults."""
        return cls().replace(**values)

    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]:
        # pickled by its values and rebuilt by the constructor: validated and read-only again
        # (a dataclass's default pickling would restore writeable arrays)
        return (_from_values, (self.to_dict(),))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, UR5Params):
            return NotImplemented
        return all(np.array_equal(getattr(self, n), getattr(other, n)) for n in _SHAPES)

    def __hash__(self) -> int:
        return hash(tuple(getattr(self, n).tobytes() for n in _SHAPES))


def _from_values(values: dict[str, Any]) -> UR5Params:
    """:meth:`UR5Params.__reduce__`'s constructor: every field given."""
    return UR5Params(**values)


@functools.lru_cache(maxsize=1)
def default_params() -> UR5Params:
    """``UR5Params()``, one shared instance: what ``UR5()`` and a controller without a model
    use. Frozen, so sharing is safe, and the hot paths' caches (:func:`cached_per_params`: the
    Pinocchio model, the layout test) then hit across runs instead of rebuilding per run."""
    return UR5Params()


_V = TypeVar("_V")


def cached_per_params(fn: Callable[[UR5Params], _V]) -> Callable[[UR5Params], _V]:
    """Cache ``fn(params)`` per parameter object, for the hot paths.

    Keyed by identity (hashing a ``UR5Params`` costs more than most of these functions);
    sound because ``UR5Params`` is frozen, and a weak reference tells a reused id apart.
    Holds at most 65 entries.
    """
    cache: dict[int, tuple[weakref.ref[UR5Params], _V]] = {}

    @functools.wraps(fn)
    def cached(params: UR5Params) -> _V:
        hit = cache.get(id(params))
        if hit is not None and hit[0]() is params:
            return hit[1]
        value = fn(params)
        if len(cache) > 64:
            cache.clear()
        cache[id(params)] = (weakref.ref(params), value)
        return value

    return cached
