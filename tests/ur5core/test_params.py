"""UR5Params: the defaults are DESIGN.md's table (typed in here from it, not read from the
code), the object is frozen, every value is overridable and validated, and the variants obey
the laws of rigid bodies (mass sum, mass-weighted COM, parallel-axis theorem)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ur5core
from ur5core import UR5Params

PI = np.pi

# DESIGN.md, "Parameters (UR5Params defaults)".
TABLE = [
    # a, d, alpha, mass, com
    (0.0, 0.089159, PI / 2, 3.7, (0, -0.02561, 0.00193)),
    (-0.425, 0.0, 0.0, 8.393, (0.2125, 0, 0.11336)),
    (-0.39225, 0.0, 0.0, 2.33, (0.15, 0, 0.0265)),
    (0.0, 0.10915, PI / 2, 1.219, (0, -0.0018, 0.01634)),
    (0.0, 0.09465, -PI / 2, 1.219, (0, 0.0018, 0.01634)),
    (0.0, 0.0823, 0.0, 0.1879, (0, 0, -0.001159)),
]
INERTIA_DIAGONALS = [
    (0.0149724, 0.0104063, 0.0149724),
    (0.0151074, 0.1338858, 0.1338858),
    (0.004095, 0.0312168, 0.0312168),
    (0.0020139, 0.0021942, 0.0020139),
    (0.0018310, 0.0021942, 0.0018310),
    (8.0625e-5, 8.0625e-5, 1.3212e-4),
]


def _about_origin(mass, com, inertia):
    """Second moment of a body about its frame's origin (parallel-axis theorem)."""
    c = np.asarray(com, dtype=float)
    return inertia + mass * (c @ c * np.eye(3) - np.outer(c, c))


def test_defaults_are_the_design_table() -> None:
    p = UR5Params()
    for i, (a, d, alpha, m, com) in enumerate(TABLE):
        assert p.a[i] == a and p.d[i] == d and p.alpha[i] == alpha, i
        assert p.masses[i] == m, i
        np.testing.assert_array_equal(p.coms[i], com)
        np.testing.assert_array_equal(p.inertias[i], np.diag(INERTIA_DIAGONALS[i]))
    np.testing.assert_array_equal(p.theta_offset, 0.0)
    np.testing.assert_array_equal(p.gravity, [0.0, 0.0, -9.81])
    np.testing.assert_array_equal(p.q_min, -2 * PI)
    np.testing.assert_array_equal(p.q_max, 2 * PI)
    np.testing.assert_array_equal(p.dq_max, 3.15)
    np.testing.assert_array_equal(p.tau_max, [150, 150, 150, 28, 28, 28])
    for name in ("friction_viscous", "friction_coulomb", "armature"):
        np.testing.assert_array_equal(getattr(p, name), 0.0)  # the report has none
    # The wrist-3 inertia that makes the closed loop stiff (DESIGN.md: about 1.3e-4 kg m^2).
    assert p.inertias[5, 2, 2] == pytest.approx(1.3e-4, rel=0.02)
    assert all(getattr(p, f.name).dtype == np.float64 for f in dataclasses.fields(p))


def test_frozen_and_read_only() -> None:
    p = UR5Params()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.masses = np.ones(6)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        p.masses[0] = 1.0
    # Caller's arrays are copied: changing them later does not change the parameters.
    m = np.full(6, 2.0)
    q = UR5Params(masses=m)
    m[0] = 99.0
    assert q.masses[0] == 2.0
    assert UR5Params() == UR5Params() and hash(UR5Params()) == hash(UR5Params())
    assert q != p


def test_every_value_is_overridable() -> None:
    p = UR5Params(d=[0.1, 0, 0, 0.1, 0.1, 0.1], gravity=[0, 0, -1.62])
    assert p.d[0] == 0.1 and p.gravity[2] == -1.62
    r = p.replace(tau_max=[10.0] * 6)
    assert r.tau_max[0] == 10.0 and r.d[0] == 0.1 and p.tau_max[0] == 150.0
    assert UR5Params.from_dict(r.to_dict()) == r
    # The gravity vector reaches the dynamics: on the Moon the gravity torque is 1.62 / 9.81.
    q = np.array([0.3, -1.0, 0.8, 0.2, 0.5, 0.1])
    moon = ur5core.UR5(UR5Params(gravity=[0, 0, -1.62])).gravity(q)
    np.testing.assert_allclose(moon, ur5core.UR5().gravity(q) * 1.62 / 9.81, rtol=1e-12, atol=1e-14)


def test_payload_merges_as_a_rigid_body() -> None:
    p = UR5Params()
    m_p, c_p = 2.5, np.array([0.01, -0.02, 0.07])
    i_p = np.diag([1e-3, 2e-3, 2.5e-3])
    q = p.with_payload(m_p, c_p, i_p)
    m6, c6, i6 = p.masses[5], p.coms[5], p.inertias[5]
    assert q.masses[5] == pytest.approx(m6 + m_p, rel=1e-15)
    np.testing.assert_allclose(q.coms[5], (m6 * c6 + m_p * c_p) / (m6 + m_p), atol=1e-15)
    # The second moment about the flange origin is additive.
    np.testing.assert_allclose(
        _about_origin(q.masses[5], q.coms[5], q.inertias[5]),
        _about_origin(m6, c6, i6) + _about_origin(m_p, c_p, i_p),
        atol=1e-14,
    )
    np.testing.assert_array_equal(q.masses[:5], p.masses[:5])  # other links untouched
    assert p.with_payload(0.0) == p


def test_scaled_multiplies_per_link() -> None:
    p = UR5Params()
    f = np.array([1.1, 0.9, 1.0, 1.2, 0.8, 1.05])
    s = p.scaled(mass=f, com=0.5, inertia=2.0)
    np.testing.assert_allclose(s.masses, p.masses * f, rtol=1e-15)
    np.testing.assert_allclose(s.coms, p.coms * 0.5, rtol=1e-15)
    np.testing.assert_allclose(s.inertias, p.inertias * 2.0, rtol=1e-15)
    np.testing.assert_array_equal(s.a, p.a)  # geometry untouched


def test_robot_object_holds_its_params() -> None:
    assert ur5core.UR5().params == UR5Params()
    heavy = UR5Params().with_payload(3.0)
    robot = ur5core.UR5(heavy)
    assert robot.params is heavy
    # The payload's weight reaches the shoulder: at q = 0 the arm is stretched horizontally.
    q = np.zeros(6)
    extra = robot.gravity(q)[1] - ur5core.UR5().gravity(q)[1]
    assert abs(extra) > 3.0 * 9.81 * 0.8  # lever arm a2 + a3 = 0.817 m


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"a": [0.0] * 5}, r"UR5Params\.a must have shape \(6,\), got \(5,\)"),
        ({"alpha": ["x"] * 6}, r"UR5Params\.alpha must be numeric"),
        ({"d": [0.0, 0.0, np.nan, 0.0, 0.0, 0.0]}, r"UR5Params\.d must be finite"),
        ({"masses": [1, 1, 0, 1, 1, 1]}, r"UR5Params\.masses must be positive"),
        (
            {"inertias": np.stack([np.diag([1.0, 1.0, 3.0])] * 6)},
            r"UR5Params\.inertias\[0\] is not a physical inertia.*I1 \+ I2 >= I3",
        ),
        (
            {"inertias": np.stack([np.array([[1, 0.5, 0], [0, 1, 0], [0, 0, 1.0]])] * 6)},
            r"UR5Params\.inertias\[0\] must be symmetric",
        ),
        (
            # asymmetric by 1e-9 kg m^2 on a 1e-3 product of inertia: within a relative 1e-5
            # tolerance, but the check is absolute (1e-12)
            {
                "inertias": np.stack(
                    [np.array([[1e-2, 1e-3, 0], [1e-3 + 1e-9, 1e-2, 0], [0, 0, 1e-2]])] * 6
                )
            },
            r"UR5Params\.inertias\[0\] must be symmetric",
        ),
        ({"q_min": [0.0] * 6, "q_max": [0.0] * 6}, r"q_min must be below q_max"),
        ({"dq_max": [0.0] * 6}, r"UR5Params\.dq_max must be positive"),
        ({"tau_max": [0.0] * 6}, r"UR5Params\.tau_max must be positive"),
        ({"friction_viscous": [-0.1] * 6}, r"UR5Params\.friction_viscous must be non-negative"),
        ({"friction_coulomb": [-0.1] * 6}, r"UR5Params\.friction_coulomb must be non-negative"),
        ({"armature": [-0.1] * 6}, r"UR5Params\.armature must be non-negative"),
        ({"masses": [1, 1, 1, 1, 1, np.inf]}, r"UR5Params\.masses must be finite"),
        (
            {"inertias": np.stack([np.diag([1.0, -1.0, 1.0])] * 6)},
            r"UR5Params\.inertias\[0\] is not a physical inertia",
        ),
        ({"tau_max": [-1.0] * 6}, r"UR5Params\.tau_max must be positive"),
        ({"gravity": [0, -9.81]}, r"UR5Params\.gravity must have shape \(3,\), got \(2,\)"),
    ],
)
def test_bad_values_name_the_field(changes, message) -> None:
    """Each rule's error names the field and what is wrong (zero limits are bad too), built
    or replaced."""
    with pytest.raises(ur5core.InvalidParameterError, match=message):
        UR5Params(**changes)
    with pytest.raises(ur5core.InvalidParameterError, match=message):
        UR5Params().replace(**changes)


def test_inertia_rules_at_their_edges() -> None:
    """A thin disc (I1 + I2 = I3, the triangle inequality's edge) is physical; a zero
    principal moment or one link's broken inequality is not, and the error names the link."""
    disc = np.diag([0.5, 0.5, 1.0])
    assert UR5Params(inertias=np.stack([disc] * 6)).inertias[2, 2, 2] == 1.0
    rounded = np.diag([0.5, 0.5, 1.0 + 1e-12])  # round-off above the edge: still accepted
    UR5Params(inertias=np.stack([rounded] * 6))
    for bad in (np.diag([0.0, 1.0, 1.0]), np.diag([0.5, 0.5, 1.01])):
        inertias = np.stack([disc] * 6)
        inertias[4] = bad
        with pytest.raises(ur5core.InvalidParameterError, match=r"inertias\[4\]"):
            UR5Params(inertias=inertias)


def test_bad_variants_name_what_is_wrong() -> None:
    p = UR5Params()
    for call, message in (
        (lambda: p.replace(mass=[1.0] * 6), r"unknown UR5Params field\(s\) \['mass'\]"),
        (lambda: p.with_payload("heavy"), r"payload mass must be a number, got 'heavy'"),
        (lambda: p.with_payload(-1.0), r"payload mass must be finite and >= 0, got -1\.0"),
        (lambda: p.with_payload(np.inf), r"payload mass must be finite"),
        (lambda: p.with_payload(1.0, com=[0.0, 0.1]), r"payload com must have shape \(3,\)"),
        (lambda: p.with_payload(1.0, inertia=np.eye(2)), r"payload inertia must have shape"),
        (lambda: p.scaled(mass=[1.0, 2.0]), r"scaled\(mass=\.\.\.\) must be a number or 6"),
        (lambda: p.scaled(com=0.0), r"scaled\(com=\.\.\.\) factors must be positive"),
        (lambda: p.scaled(inertia=np.nan), r"scaled\(inertia=\.\.\.\) factors must be positive"),
        (lambda: p.with_payload(np.nan), r"payload mass must be finite and >= 0, got nan"),
        (lambda: p.with_payload(None), r"payload mass must be a number, got None"),  # type: ignore[arg-type]
        (lambda: p.scaled(mass=0.0), r"scaled\(mass=\.\.\.\) factors must be positive"),
        (lambda: p.scaled(com="abc"), r"scaled\(com=\.\.\.\) must be a number or 6 numbers"),
        (lambda: ur5core.UR5("ur5"), r"UR5\(params\) needs a UR5Params, got 'ur5'"),  # type: ignore[arg-type]
    ):
        with pytest.raises(ur5core.InvalidParameterError, match=message):
            call()


def test_default_payload_is_a_point_mass_at_the_flange() -> None:
    """``with_payload(m)``: COM at the flange origin, no inertia of its own (the docstring)."""
    p = UR5Params()
    m_p = 1.7
    q = p.with_payload(m_p)
    m6, c6, i6 = p.masses[5], p.coms[5], p.inertias[5]
    assert q.masses[5] == pytest.approx(m6 + m_p, rel=1e-15)
    np.testing.assert_allclose(q.coms[5], m6 * c6 / (m6 + m_p), atol=1e-15)
    np.testing.assert_allclose(
        _about_origin(q.masses[5], q.coms[5], q.inertias[5]),
        _about_origin(m6, c6, i6),  # a point mass at the origin adds no second moment there
        atol=1e-15,
    )
    assert q == p.with_payload(m_p, (0.0, 0.0, 0.0), np.zeros((3, 3)))


def test_scalar_factors_apply_to_every_link() -> None:
    p = UR5Params()
    s = p.scaled(mass=1.5)
    np.testing.assert_allclose(s.masses, p.masses * 1.5, rtol=1e-15)
    np.testing.assert_array_equal(s.coms, p.coms)  # the other factors default to 1
    np.testing.assert_array_equal(s.inertias, p.inertias)
    np.testing.assert_array_equal(p.scaled(com=0.5).masses, p.masses)
    assert p.scaled() == p


def test_equality_with_other_types_is_not_implemented() -> None:
    """Comparing with a non-UR5Params falls back to Python's default (identity): False."""
    p = UR5Params()
    assert (p == "ur5") is False and (p != "ur5") is True
    assert p.__eq__("ur5") is NotImplemented
    assert (p == p.replace(d=p.d + 1e-3)) is False
    assert hash(p) != hash(p.replace(d=p.d + 1e-3))


def test_per_params_cache_tells_objects_apart() -> None:
    """Results cached per object: a new object (possibly at a freed object's id) is computed
    afresh, and more objects than the cache holds still get their own answer."""
    from ur5core.kinematics import has_ur_layout

    alpha = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])
    for k in range(150):
        ur = k % 2 == 0
        p = UR5Params(alpha=alpha if ur else alpha + 0.1)
        assert has_ur_layout(p) is ur, k
        assert has_ur_layout(p) is ur, k  # the cached answer
        del p


def test_the_default_parameters_are_one_shared_instance() -> None:
    """``UR5()`` and a controller without a model share ``default_params()``: equal to a fresh
    ``UR5Params()``, frozen, and the same object (the per-object caches then hit)."""
    from ur5core import controllers
    from ur5core.params import default_params

    shared = default_params()
    assert shared == UR5Params() and shared is default_params()
    assert ur5core.UR5().params is shared and controllers.make("pd").model is shared
    with pytest.raises(dataclasses.FrozenInstanceError):
        shared.masses = np.ones(6)  # type: ignore[misc]
    assert not shared.masses.flags.writeable
    with pytest.raises(ValueError, match="WRITEABLE"):  # and cannot be made writeable again
        shared.masses.setflags(write=True)


def test_pickled_parameters_come_back_validated_and_read_only() -> None:
    """A pickle round trip (Dask, multiprocessing, copy) gives the same values to the bit,
    through the constructor: read-only arrays, and a bad pickled value is refused."""
    import copy
    import pickle

    p = UR5Params().with_payload(1.7).replace(armature=np.linspace(0.1, 0.6, 6))
    for q in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p)):
        assert q == p and q is not p
        for name in ("a", "masses", "inertias", "armature"):
            got, want = getattr(q, name), getattr(p, name)
            assert got.tobytes() == want.tobytes() and not got.flags.writeable
    reduced = p.__reduce__()
    values = dict(reduced[1][0], masses=[-1.0] * 6)
    with pytest.raises(ur5core.UR5Error):
        reduced[0](values)
