"""Forward kinematics, DH frames and the geometric Jacobian (report section 2.1, 2.3).

Convention: ``T_a_b`` is the pose of frame b in frame a, ``p_a = T_a_b @ p_b``. The base frame
is DH frame 0 (z up along joint 1); the flange is DH frame 6. Every function broadcasts over
the leading axes of ``q``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_joints
from .params import UR5Params, cached_per_params
from .transforms import cos_sin, cross_columns, dot_columns

__all__ = [
    "dh_transforms",
    "fk",
    "flange_positions_unchecked",
    "frame_axes_unchecked",
    "frames",
    "frames_unchecked",
    "has_ur_layout",
    "jacobian",
    "jacobian_of_frames",
    "position_jacobian_unchecked",
    "ur_jacobian_inverse_unchecked",
]


def dh_transforms(params: UR5Params, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Link transforms ``T_{i-1,i} = Rz(theta) Tz(d) Tx(a) Rx(alpha)``, (..., 6, 4, 4).

    ``q`` is trusted here (already validated); this is the hot path.
    """
    theta = q + params.theta_offset
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(params.alpha), np.sin(params.alpha)
    A = np.zeros(q.shape + (4, 4))
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = params.a * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = params.a * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = params.d
    A[..., 3, 3] = 1.0
    return A


def frames(params: UR5Params, q: ArrayLike) -> NDArray[np.float64]:
    """Poses ``T_base_i`` of DH frames 0..6, shape (..., 7, 4, 4).

    Args:
        q: (..., 6) joint angles [rad].
    """
    return frames_unchecked(params, as_joints(q))


def frames_unchecked(params: UR5Params, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`frames` of a trusted float64 ``q`` (..., 6), the products in place (the collision
    checks' link poses)."""
    A = dh_transforms(params, q)
    out = np.empty(q.shape[:-1] + (7, 4, 4))
    out[..., 0, :, :] = np.eye(4)
    out[..., 1, :, :] = A[..., 0, :, :]  # the identity times A_1
    for i in range(1, 6):
        np.matmul(out[..., i, :, :], A[..., i, :, :], out=out[..., i + 1, :, :])
    return out


def frame_axes_unchecked(
    params: UR5Params, q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The DH frames of :func:`frames` as axes in a (3, N) layout, for the batched laws.

    Returns ``(x_6, y_6, z, o)``: the flange's x and y axes (3, N), the z axes (7, 3, N) and
    origins (7, 3, N) [m] of DH frames 0..6, base frame (``frames(q)[n, i, :3, 2]`` is
    ``z[i, :, n]``). ``q`` (N, 6) trusted. Frame i from frame i-1 ``(X, Y, Z, O)`` by
    ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``: ``x_i = c X + s Y``, with ``v = c Y - s X``
    ``y_i = ca v + sa Z``, ``z_i = ca Z - sa v``, ``o_i = O + d Z + a x_i`` (terms with a zero
    ``a``, ``d`` or ``sa`` left out): a few dozen numpy operations on rows of N values in
    place of six (N, 4, 4) matrix products.
    """
    n = q.shape[0]
    th = (q + params.theta_offset).T
    ct, st = cos_sin(th)
    ca, sa = np.cos(params.alpha), np.sin(params.alpha)
    z = np.empty((7, 3, n))
    o = np.empty((7, 3, n))
    z[0] = [[0.0], [0.0], [1.0]]
    o[0] = 0.0
    x: NDArray[np.float64] = np.array([[1.0], [0.0], [0.0]])
    y: NDArray[np.float64] = np.array([[0.0], [1.0], [0.0]])
    for i in range(6):
        c, s, Z = ct[i], st[i], z[i]
        x, v = c * x + s * y, c * y - s * x
        if sa[i] == 0.0:
            y, z[i + 1] = ca[i] * v, ca[i] * Z
        else:
            y, z[i + 1] = ca[i] * v + sa[i] * Z, ca[i] * Z - sa[i] * v
        oi = o[i] + params.d[i] * Z if params.d[i] != 0.0 else o[i]
        o[i + 1] = oi + params.a[i] * x if params.a[i] != 0.0 else oi
    return x, y, z, o


@cached_per_params
def has_ur_layout(params: UR5Params) -> bool:
    """True when the DH table has the UR layout that the closed forms assume (here and in
    :mod:`ur5core.ik`).

    alpha = (pi/2, 0, 0, pi/2, -pi/2, 0), a1 = a4 = a5 = a6 = 0, d2 = d3 = 0 (any lengths
    and joint offsets otherwise). Cached per parameter object.
    """
    a, d, alpha = params.a, params.d, params.alpha
    return bool(
        np.allclose(alpha, _UR_ALPHA, rtol=0.0, atol=1e-15)
        and a[0] == a[3] == a[4] == a[5] == 0.0
        and d[1] == d[2] == 0.0
    )


_UR_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])


#: Configurations per chunk of the batched closed form (its temporaries stay in cache).
FK_CHUNK = 4096


def _fk_closed_form(params: UR5Params, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``T_base_flange`` of the UR layout in closed form, (..., 4, 4), C-contiguous.

    With ``R_0_1 = Rz(t1) Rx(pi/2)`` (columns x1 = (c1, s1, 0), y1 = z0, z1 = (s1, -c1, 0)) and
    ``R_1_6 = Rz(t234) Ry(-t5) Rz(t6)``, the flange origin is
    ``o1 + (a2 c2 + a3 c23 + d5 s234) x1 + (a2 s2 + a3 s23 - d5 c234) y1 + d4 z1 + d6 z6``.
    Computed chunk by chunk into a (4, 4, chunk) buffer (contiguous writes, in cache) that is
    then copied into the (N, 4, 4) result.
    """
    th = q + params.theta_offset
    batch = th.shape[:-1]
    th = th.reshape(-1, 6)
    n = th.shape[0]
    out = np.empty((n, 4, 4))
    buf = np.empty((4, 4, min(n, FK_CHUNK)))
    buf[3, :3] = 0.0
    buf[3, 3] = 1.0
    for i0 in range(0, n, FK_CHUNK):
        i1 = min(n, i0 + FK_CHUNK)
        T = buf[:, :, : i1 - i0]
        _fk_chunk(params, th[i0:i1], T)
        out[i0:i1] = T.transpose(2, 0, 1)
    return out.reshape(batch + (4, 4))


def _ur_trig(th: NDArray[np.float64], n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """cos and sin (n, m) of the first ``n`` of ``t1, t2, t2 + t3, t2 + t3 + t4, t5, t6``, the
    angles of the UR layout's closed form, from DH angles ``th`` (m, 6)."""
    t1, t2, t3, t4, t5, t6 = th.T
    t23 = t2 + t3
    ang = np.stack([t1, t2, t23, t23 + t4, t5, t6][:n])
    return cos_sin(ang)


def _ur_origin(
    params: UR5Params, c: NDArray[np.float64], s: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The flange origin's x, y, z rows (m,) from :func:`_ur_trig`'s ``c``, ``s``."""
    a2, a3 = float(params.a[1]), float(params.a[2])
    d1, d4, d5, d6 = (float(params.d[i]) for i in (0, 3, 4, 5))
    c1, c2, c23, c234, c5 = c[:5]
    s1, s2, s23, s234, s5 = s[:5]
    px = a2 * c2 + a3 * c23 + d5 * s234 + d6 * (-c234 * s5)
    pz = d4 + d6 * c5
    return (
        c1 * px + s1 * pz,
        s1 * px - c1 * pz,
        a2 * s2 + a3 * s23 - d5 * c234 + d6 * (-s234 * s5) + d1,
    )


def _fk_chunk(params: UR5Params, th: NDArray[np.float64], T: NDArray[np.float64]) -> None:
    """Rows 0..2 of ``T`` (4, 4, m) from DH angles ``th`` (m, 6)."""
    c, s = _ur_trig(th, 6)
    c1, c2, c23, c234, c5, c6 = c
    s1, s2, s23, s234, s5, s6 = s
    # R_1_6 = Rz(t234) @ [[c5 c6, -c5 s6, -s5], [s6, c6, 0], [s5 c6, -s5 s6, c5]]
    c5c6, c5s6 = c5 * c6, c5 * s6
    r00 = c234 * c5c6 - s234 * s6
    r01 = -c234 * c5s6 - s234 * c6
    r02 = -c234 * s5
    r20 = s5 * c6
    r21 = -s5 * s6
    # world = [x1 y1 z1] @ local: row x = c1 * l0 + s1 * l2, row y = s1 * l0 - c1 * l2.
    T[0, 0] = c1 * r00 + s1 * r20
    T[0, 1] = c1 * r01 + s1 * r21
    T[0, 2] = c1 * r02 + s1 * c5
    T[1, 0] = s1 * r00 - c1 * r20
    T[1, 1] = s1 * r01 - c1 * r21
    T[1, 2] = s1 * r02 - c1 * c5
    T[2, 0] = s234 * c5c6 + c234 * s6
    T[2, 1] = c234 * c6 - s234 * c5s6
    T[2, 2] = -s234 * s5
    T[0, 3], T[1, 3], T[2, 3] = _ur_origin(params, c, s)


def flange_positions_unchecked(params: UR5Params, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """(m, 3) flange origins [m] of the configurations ``q`` (m, 6) (trusted float64).

    ``fk(params, q)[:, :3, 3]`` without the orientations (the same values, bitwise: one
    closed form, :func:`_ur_origin`, for both); other tables take :func:`fk`. The simulator's
    output grid (``p``, ``p_d``) uses it.
    """
    if not has_ur_layout(params):
        return fk(params, q)[:, :3, 3]
    out = np.empty((q.shape[0], 3))
    out[:, 0], out[:, 1], out[:, 2] = _ur_origin(params, *_ur_trig(q + params.theta_offset, 5))
    return out


def _fk_scalar(params: UR5Params, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The closed form for one configuration with ``math`` (no per-op numpy overhead)."""
    th = (q + params.theta_offset).tolist()
    a2, a3 = float(params.a[1]), float(params.a[2])
    d1, d4, d5, d6 = (float(params.d[i]) for i in (0, 3, 4, 5))
    t23 = th[1] + th[2]
    t234 = t23 + th[3]
    c1, s1 = math.cos(th[0]), math.sin(th[0])
    c5, s5 = math.cos(th[4]), math.sin(th[4])
    c6, s6 = math.cos(th[5]), math.sin(th[5])
    c234, s234 = math.cos(t234), math.sin(t234)
    r00 = c234 * c5 * c6 - s234 * s6
    r01 = -c234 * c5 * s6 - s234 * c6
    r02 = -c234 * s5
    r12 = -s234 * s5
    r20, r21 = s5 * c6, -s5 * s6
    px = a2 * math.cos(th[1]) + a3 * math.cos(t23) + d5 * s234 + d6 * r02
    py = a2 * math.sin(th[1]) + a3 * math.sin(t23) - d5 * c234 + d6 * r12
    pz = d4 + d6 * c5
    return np.array(
        [
            [c1 * r00 + s1 * r20, c1 * r01 + s1 * r21, c1 * r02 + s1 * c5, c1 * px + s1 * pz],
            [s1 * r00 - c1 * r20, s1 * r01 - c1 * r21, s1 * r02 - c1 * c5, s1 * px - c1 * pz],
            [s234 * c5 * c6 + c234 * s6, c234 * c6 - s234 * c5 * s6, r12, py + d1],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk(params: UR5Params, q: ArrayLike) -> NDArray[np.float64]:
    """Flange pose ``T_base_flange``, shape (..., 4, 4).

    Uses the closed form of the UR layout (a few tenths of a microsecond per configuration
    in a large batch) and falls back to the product of the DH transforms for any other
    table.

    Args:
        q: (..., 6) joint angles [rad].
    """
    q = as_joints(q)
    if has_ur_layout(params):
        if q.ndim == 1:
            return _fk_scalar(params, q)
        return _fk_closed_form(params, q)
    A = dh_transforms(params, q)
    T = A[..., 0, :, :]
    for i in range(1, 6):
        T = T @ A[..., i, :, :]
    return T


def _jacobian_scalar(
    params: UR5Params, q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Flange position (3,) and geometric Jacobian (6, 6) of one configuration of the UR
    layout, with ``math`` (the position is a by-product: callers need not run FK too).

    Joint axes: z0 = (0, 0, 1); z1 = z2 = z3 = (s1, -c1, 0); z4 = s234 x1 - c234 z0;
    z5 = the tool axis. Origins: o1 = (0, 0, d1), o2 = o1 + a2 (c2 x1 + s2 z0),
    o3 = o2 + a3 (c23 x1 + s23 z0), o4 = o3 + d4 z1, o5 = o4 + d5 z4, flange p = o5 + d6 z5.
    """
    th = (q + params.theta_offset).tolist()
    a2, a3 = float(params.a[1]), float(params.a[2])
    d1, d4, d5, d6 = (float(params.d[i]) for i in (0, 3, 4, 5))
    t23 = th[1] + th[2]
    t234 = t23 + th[3]
    c1, s1 = math.cos(th[0]), math.sin(th[0])
    c2, s2 = math.cos(th[1]), math.sin(th[1])
    c23, s23 = math.cos(t23), math.sin(t23)
    c234, s234 = math.cos(t234), math.sin(t234)
    c5, s5 = math.cos(th[4]), math.sin(th[4])
    # Coordinates along x1 (horizontal, in the arm's plane) and z0 (up), relative to o1.
    h2, v2 = a2 * c2, a2 * s2
    h3, v3 = h2 + a3 * c23, v2 + a3 * s23
    h5, v5 = h3 + d5 * s234, v3 - d5 * c234
    # Tool axis z5 = (-s5 c234) x1 + (-s5 s234) z0 + c5 z1.
    zh, zv = -s5 * c234, -s5 * s234
    hp, vp, lp = h5 + d6 * zh, v5 + d6 * zv, d4 + d6 * c5  # flange: along x1, z0, z1
    px, py = c1 * hp + s1 * lp, s1 * hp - c1 * lp
    z5 = (c1 * zh + s1 * c5, s1 * zh - c1 * c5, zv)

    def col_z1(h: float, v: float) -> tuple[float, float, float]:
        # z1 x (p - o) for o at (h, v) in the arm's plane, in frame 1 = (x1, z0, z1):
        # z1 x (dh x1 + dv z0 + dl z1) = dh z0 - dv x1.
        dh, dv = hp - h, vp - v
        return (-dv * c1, -dv * s1, dh)

    j2, j3, j4 = col_z1(0.0, 0.0), col_z1(h2, v2), col_z1(h3, v3)
    # z4 = s234 x1 - c234 z0, o4 at (h3, v3, d4): r = (hp - h3) x1 + (vp - v3) z0 + (lp - d4) z1.
    rh, rv, rl = hp - h3, vp - v3, lp - d4
    # (x1, z0, z1) is frame 1 (y1 = z0), right-handed: x1 x z0 = z1, z0 x z1 = x1,
    # z1 x x1 = z0. Then z4 x r = (s234 rv + c234 rh) z1 - s234 rl z0 - c234 rl x1.
    ch = -c234 * rl
    cv = -s234 * rl
    cl = s234 * rv + c234 * rh
    j5 = (c1 * ch + s1 * cl, s1 * ch - c1 * cl, cv)
    z1 = (s1, -c1, 0.0)
    z4 = (s234 * c1, s234 * s1, -c234)
    return np.array([px, py, vp + d1]), np.array(
        [
            [-py, j2[0], j3[0], j4[0], j5[0], 0.0],
            [px, j2[1], j3[1], j4[1], j5[1], 0.0],
            [0.0, j2[2], j3[2], j4[2], j5[2], 0.0],
            [0.0, z1[0], z1[0], z1[0], z4[0], z5[0]],
            [0.0, z1[1], z1[1], z1[1], z4[1], z5[1]],
            [1.0, 0.0, 0.0, 0.0, z4[2], z5[2]],
        ]
    )


def jacobian(params: UR5Params, q: ArrayLike) -> NDArray[np.float64]:
    """Geometric Jacobian of the flange, shape (..., 6, 6), base frame.

    Rows ``[v; w]``: linear velocity of the flange origin, then angular velocity, so that
    ``[v; w] = J @ dq``. Column i is ``[z_{i-1} x (o_6 - o_{i-1}); z_{i-1}]`` (section 2.3).
    One configuration of the UR layout takes a closed-form path (a few microseconds).
    """
    q = as_joints(q)
    if q.ndim == 1 and has_ur_layout(params):
        return _jacobian_scalar(params, q)[1]
    return jacobian_of_frames(frames(params, q))


def position_jacobian_unchecked(
    params: UR5Params, q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Flange position ``p`` (3,) [m] and geometric Jacobian ``J`` (6, 6) (as
    :func:`jacobian`), base frame, of one configuration, from one pass of the kinematics.

    The tool axis (flange z) is ``J[3:, 5]``. ``q`` (6,) float64 [rad] is trusted (not
    validated): this is the hot path of step-by-step integrators.
    """
    if has_ur_layout(params):
        return _jacobian_scalar(params, q)
    F = frames(params, q)
    return F[6, :3, 3], jacobian_of_frames(F)


def ur_jacobian_inverse_unchecked(
    z: NDArray[np.float64], o: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``J^-1`` (6, 6, N) of the UR layout's Jacobian (:func:`jacobian`: flange origin, base
    frame) in closed form, ``[:, :, n]`` the inverse at sample n, from the frames' axes ``z``
    and origins ``o`` (7, 3, N) of :func:`frame_axes_unchecked` (``has_ur_layout`` trusted).

    With ``a = z_1 = z_2 = z_3`` (joints 2 - 4 parallel) and ``c = o_5`` on the axes of joints
    5 and 6 (``a_5 = 0``), ``J dq = (v, w)`` at the flange ``p`` is, at ``c``,
    ``v_c = v + w x (c - p) = sum_{i<4} z_i x (c - o_i) dq_i`` and
    ``w = z_0 dq_0 + a s + z_4 dq_4 + z_5 dq_5`` with ``s = dq_1 + dq_2 + dq_3``. Then
    ``a . v_c`` gives ``dq_0`` (shoulder: ``a . (z_0 x (c - o_0))``), the 3 x 3 system
    ``[a z_4 z_5] (s, dq_4, dq_5) = w - z_0 dq_0`` the wrist (``a . (z_4 x z_5)``), and
    ``v_c - (z_0 x (c - o_0)) dq_0 = a x sum_{i=1..3} (c - o_i) dq_i`` with ``s`` the elbow: a
    2 x 2 system in the plane normal to ``a`` (``a . ((o_1 - o_2) x (o_1 - o_3))``). Each row of
    ``J^-1`` is a few cross products (about 60 numpy operations on rows of N values: 0.35 ms
    at N = 5001, a seventh of LAPACK's batched inverse). At a singular sample the divisions
    are by zero or nearly so: its rows are huge or not finite (without warnings).
    """
    n = z.shape[2]
    z0, a, z4, z5 = z[0], z[1], z[4], z[5]
    c = o[5]
    delta = c - o[6]  # c - p
    inv = np.empty((6, 6, n))
    with np.errstate(divide="ignore", invalid="ignore"):
        # A row (r_v, r_w) of J^-1 is the functional r_v . v + r_w . w; v_c . y is
        # v . y + w . (delta x y).
        m0 = cross_columns(z0, c - o[0])
        den0 = 1.0 / dot_columns(a, m0)
        row0 = inv[0]
        row0[:3] = a * den0
        row0[3:] = cross_columns(delta, row0[:3])
        # the wrist, by Cramer's rule: s, dq_4, dq_5 from w - z_0 dq_0
        n45, n5a, na4 = cross_columns(z4, z5), cross_columns(z5, a), cross_columns(a, z4)
        det_w = 1.0 / dot_columns(a, n45)
        S = np.empty((6, n))
        for k, normal in ((None, n45), (4, n5a), (5, na4)):
            row = S if k is None else inv[k]
            np.multiply(row0, -dot_columns(z0, normal) * det_w, out=row)
            row[3:] += normal * det_w
        # the elbow: x_2 (o_1 - o_2) + x_3 (o_1 - o_3) equals, in the plane normal to a,
        # g = (v_c - m0 dq_0) x a - (c - o_1) s (Cramer's rule with f x a and a x e, both
        # normal to a, drops g's part along a)
        e, f, d1 = o[1] - o[2], o[1] - o[3], c - o[1]
        den = 1.0 / dot_columns(a, cross_columns(e, f))
        for k, (x, y) in ((2, (f, a)), (3, (a, e))):
            side = cross_columns(x, y) * den
            u = cross_columns(a, side)
            row = inv[k]
            np.multiply(row0, -dot_columns(m0, u), out=row)
            row[:3] += u
            row[3:] += cross_columns(delta, u)
            row -= dot_columns(d1, side) * S
        np.subtract(S, inv[2], out=inv[1])
        inv[1] -= inv[3]
    return inv


def jacobian_of_frames(F: NDArray[np.float64]) -> NDArray[np.float64]:
    """The geometric Jacobian (..., 6, 6) of the flange (as :func:`jacobian`, rows ``[v; w]``,
    base frame) from the DH frames ``F`` (..., 7, 4, 4) of :func:`frames` [m].

    For callers that also need the frames (the flange pose is ``F[..., 6]``).
    """
    z = F[..., :6, :3, 2]
    o = F[..., :6, :3, 3]
    o_e = F[..., 6:7, :3, 3]
    J = np.empty(F.shape[:-3] + (6, 6))
    J[..., :3, :] = np.swapaxes(np.cross(z, o_e - o), -1, -2)
    J[..., 3:, :] = np.swapaxes(z, -1, -2)
    return J
