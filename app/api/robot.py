"""``GET /api/robot``: the parameters of the arm the service models."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from ..deps import RobotDep

router = APIRouter(prefix="/api", tags=["robot"])


@router.get("/robot")
async def robot_parameters(robot: RobotDep) -> dict[str, Any]:
    """DH table, masses, centres of mass, inertias, gravity and limits (SI units, radians).

    ``coms[i]`` and ``inertias[i]`` are expressed in DH frame i+1; standard DH convention
    ``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.
    """
    return {
        "name": "UR5",
        "dof": 6,
        "convention": "standard DH; base = DH frame 0 (z up along joint 1); flange = frame 6",
        "params": robot.params.to_dict(),
    }
