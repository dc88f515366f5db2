"""The contact check of a run: its first contact as a ``"contact"`` event, its minimum
clearance as the ``min_clearance`` metric.

No contact dynamics: the simulated arm passes through itself, the floor and boxes; the check
only reports, from the output samples (:func:`ur5core.clearance.path_clearance`, the first
colliding sample exactly, the minimum to 1 mm). The set-point of a joint-space run is checked
too: the report's regulation target ``qd = [pi/4, pi/2, pi/8, pi/3, pi/4, pi/5]`` (4.1.x)
lies about 0.76 m below the floor, so its runs can only reach it through the floor.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..clearance import path_clearance
from ..collision import FLOOR, LINK_NAMES, Environment, collision
from ..params import UR5Params
from .run import RunEvent

__all__ = ["MAX_CHECKS", "PASSES_THROUGH", "contact_check"]

#: Beyond about this many checked samples only the first contact is pinned (the minimum
#: clearance stays a certified lower bound).
MAX_CHECKS = 4000
PASSES_THROUGH = "no contact dynamics: the simulated arm passes through"


def _kind(pair: tuple[str, str]) -> str:
    other = pair[1]
    return "self" if other in LINK_NAMES else "floor" if other == FLOOR else "box"


def _target_note(
    plant: UR5Params, qd: NDArray[np.float64], environment: Environment | None
) -> dict[str, Any] | None:
    """The collision state of the final set-point ``qd`` (6,) when it collides, else None."""
    if not np.all(np.isfinite(qd)):
        return None
    c = collision(plant, qd, environment)
    if not bool(c.colliding):
        return None
    pair = c.pairs[0]
    d = float(c.min_distance)
    where = f"{-d * 1000:.0f} mm into the {pair[1].replace('_', ' ')}"
    return {
        "pair": list(pair),
        "kind": _kind(pair),
        "distance": d,
        "text": f"the set-point qd itself collides ({pair[0].replace('_', ' ')} {where}): "
        "the arm can only reach it by passing through",
    }


def contact_check(
    plant: UR5Params,
    arrays: dict[str, NDArray[np.float64]],
    environment: Environment | None,
) -> tuple[list[RunEvent], float | None]:
    """The ``"contact"`` event (at most one: the first colliding sample) and the smallest
    signed distance [m] of a run's output samples ``arrays`` (``t`` (N,), ``q`` (N, 6),
    ``qd`` (N, 6)).

    The event's ``data``: ``pairs`` the colliding pairs at that sample (deepest first),
    ``kind`` of the deepest (``"self"``, ``"floor"``, ``"box"``), ``distance`` its signed
    distance [m], ``passes_through`` (always true) with ``note``, and ``target`` the state of
    the final set-point when it collides itself (or None).
    """
    t, q = arrays["t"], arrays["q"]
    if not q.shape[0]:
        return [], None
    finite = np.isfinite(q)
    if finite.all():  # the usual case, without a row-wise pass
        n = q.shape[0]
    else:
        ok = finite.all(axis=1)
        if not ok.any():
            return [], None
        n = int(np.argmin(ok))  # a diverged run: up to its first NaN
    clear = path_clearance(plant, q[:n], environment, t=t[:n], max_checks=MAX_CHECKS)
    events = []
    if clear.first_contact is not None and clear.t_contact is not None:
        pair = clear.contact_pairs[0]
        target = _target_note(plant, arrays["qd"][-1], environment)
        events.append(
            RunEvent(
                clear.t_contact,
                "contact",
                {
                    "pairs": [list(p) for p in clear.contact_pairs],
                    "kind": _kind(pair),
                    "distance": clear.contact_distance,
                    "passes_through": True,
                    "note": PASSES_THROUGH,
                    "target": target,
                },
            )
        )
    return events, clear.min_distance
