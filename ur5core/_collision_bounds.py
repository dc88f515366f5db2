"""Vectorized pair bounds and exact floor distances of many configurations at once.

Everything here is numpy over a batch ``Q (N, 6)``, without a Python loop per configuration or
per pair: the DH frames of the seven links, then

* **link / link**: the distance of the two links' bounding capsules, ``s - r_i - r_j`` with
  ``s`` the distance of their segments (closed form, Ericson, *Real-Time Collision Detection*
  5.1.9), a lower bound of the hulls' signed distance (see :mod:`ur5core._collision_check`);
* **link / box**: a lower bound of the capsule's signed distance to the box, in the box's
  frame (see :func:`capsule_box_bounds`);
* **link / floor**: exact, ``min_v z(v) - floor_z`` over the hull's vertices ``v`` (the lowest
  point of a convex polytope is one of its vertices), which is what coal's half-space test
  returns (its witness points are that vertex and its projection on the plane).

Rounding can put a closed-form bound a few ulps above the true distance; the caller lowers
every bound by a slack before comparing (``_collision_check._SLACK``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def segment_distances(p1: F64, q1: F64, p2: F64, q2: F64) -> F64:
    """Distances of the segments ``[p1, q1]`` and ``[p2, q2]`` (..., 3) -> (...).

    Ericson 5.1.9 (clamp the line parameters to the segments, the second one first when it
    leaves [0, 1]), with the parallel case (no unique closest points) taking ``s = 0``.
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...k,...k->...", d1, d1)
    e = np.einsum("...k,...k->...", d2, d2)
    f = np.einsum("...k,...k->...", d2, r)
    c = np.einsum("...k,...k->...", d1, r)
    b = np.einsum("...k,...k->...", d1, d2)
    a = np.maximum(a, 1e-300)  # a capsule of zero length is a sphere: any s is its point
    e = np.maximum(e, 1e-300)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    low, high = t < 0.0, t > 1.0
    s = np.where(low, np.clip(-c / a, 0.0, 1.0), np.where(high, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    gap = r + s[..., None] * d1 - t[..., None] * d2
    return np.sqrt(np.einsum("...k,...k->...", gap, gap))


def capsule_box_bounds(p: F64, q: F64, radius: F64, half: F64) -> F64:
    """Lower bounds of the signed distance of capsules ``[p, q] (..., 3)`` of ``radius`` (...)
    to the boxes ``|x_k| <= half_k`` (..., 3), all in the box's frame.

    Per axis k, the segment's coordinates span ``[lo_k, hi_k]``; every point of it is at
    least ``g_k = max(lo_k - h_k, -h_k - hi_k, 0)`` outside the slab ``|x_k| <= h_k``, so at
    least ``|g|`` from the box: the capsule's distance is at least ``|g| - r``, and when
    ``|g| > 0`` the segment is outside the box and the capsule penetrates it by at most
    ``r - |g|`` (translate it along the segment's separating direction). Either way a
    translation by ``t_k = min(h_k - lo_k + r, hi_k + r + h_k)`` along axis k separates the
    two projections on that axis, hence the shapes: the depth is at most ``min_k t_k`` (the
    only bound used when ``|g| = 0``). A subset (the hull) is no closer and penetrates no
    deeper than the capsule.
    """
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    g = np.maximum(np.maximum(lo - half, -half - hi), 0.0)
    outside = np.sqrt(np.einsum("...k,...k->...", g, g))
    r = radius
    depth = np.minimum(half - lo, hi + half).min(axis=-1) + r  # max(.., 0): depth >= 0 below
    inside = -np.maximum(depth, 0.0)
    return np.where(outside > 0.0, np.maximum(outside - r, inside), inside)


def floor_distances(frames: F64, vertices: F64) -> F64:
    """The heights (N, 6) [m] of the lowest hull points of links 1..6: their exact distances to
    a floor at z = 0 (callers subtract the floor's height).

    Args:
        frames: (N, 7, 4, 4) link poses (:func:`ur5core.kinematics.frames_unchecked`).
        vertices: (6, 3, M) hull vertices of links 1..6 in their frames, padded to M columns
            by repeating a vertex (which changes no minimum): :func:`padded`.

    One stacked product (the rotations' z rows by the vertices) per chunk of configurations
    (its (chunk, 6, M) heights stay in cache: faster than one product per link, timed).
    """
    N = len(frames)
    out = np.empty((N, len(vertices)))
    for n0 in range(0, N, _CHUNK):
        z_rows = frames[n0 : n0 + _CHUNK, 1:, 2:3, :3]  # (n, 6, 1, 3)
        out[n0 : n0 + _CHUNK] = (z_rows @ vertices)[:, :, 0, :].min(axis=-1)
    out += frames[:, 1:, 2, 3]
    return out


def padded(hulls: tuple[F64, ...]) -> F64:
    """Vertices (n_i, 3) of several hulls as one (len(hulls), 3, max n_i) array, each padded
    by repeating its first vertex."""
    M = max(len(h) for h in hulls)
    return np.stack([np.concatenate([h, np.repeat(h[:1], M - len(h), axis=0)]).T for h in hulls])


def lowest_vertices(frames: F64, hulls: tuple[F64, ...], link: NDArray[np.intp]) -> F64:
    """The lowest hull vertex (n, 3) of link ``link[k]`` (1..6) at pose ``frames[k]`` (n, 7,
    4, 4), in the base frame [m] (the first one of the vertices at the same height)."""
    out = np.empty((len(link), 3))
    for i in np.unique(link).tolist():
        on = np.flatnonzero(link == i)
        T = frames[on, i]
        V = hulls[i - 1]
        k = (T[:, 2, :3] @ V.T).argmin(axis=1)
        out[on] = np.einsum("nij,nj->ni", T[:, :3, :3], V[k]) + T[:, :3, 3]
    return out


_CHUNK = 256  # configurations per product in floor_distances (timed: 256 < 1024 < 4096)
