"""The reproduction report's identification section: what the regressor was built for.

:func:`section` designs the default excitation (:func:`ur5core.identification.excitation`),
compares its condition number with random trajectories of the same family, bounds and
collision check (nine seeds, the median, all on the same dense grid), identifies a plant
with a 2 kg payload and friction from a noise-free and from a noisy simulated experiment,
and validates the noisy estimate on a second (random) trajectory against the noise floor.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import identification as idn
from ..identification.excitation import DENSE_SAMPLES, _ClearDraws, _condition, _resolve_bounds
from ..params import UR5Params
from ..regressor import base_parameters

__all__ = ["RANDOM_SEEDS", "random_conditions", "section"]

#: The identified plant: an unknown 2 kg payload and friction on every joint.
PLANT = (
    UR5Params()
    .with_payload(2.0, np.array([0.0, 0.0, 0.05]))
    .replace(
        friction_viscous=np.array([0.8, 0.9, 0.6, 0.2, 0.2, 0.1]),
        friction_coulomb=np.array([2.0, 2.5, 1.5, 0.5, 0.4, 0.3]),
    )
)
#: The random references' seeds (none of them the design's own draws).
RANDOM_SEEDS = tuple(range(100, 109))


def random_conditions(design: idn.Excitation, seeds: tuple[int, ...] = RANDOM_SEEDS) -> list[float]:
    """Condition numbers of collision-free random trajectories of the design's family and
    bounds (one per seed) on the design's dense grid."""
    traj, p = design.trajectory, design.params
    bounds = (design.q_min, design.q_max, design.dq_max, design.ddq_max)
    t = np.linspace(0.0, traj.period, DENSE_SAMPLES, endpoint=False)
    return [
        _condition(
            p,
            _ClearDraws(
                p, np.random.default_rng(s), traj.harmonics, traj.period, bounds, environment=None
            )(),
            t,
        )  # fmt: skip
        for s in seeds
    ]


def _truth(plant: UR5Params) -> np.ndarray:
    return np.concatenate(
        [base_parameters(plant).values, plant.friction_viscous, plant.friction_coulomb]
    )


def section(say: Callable[[str], None] = lambda s: None) -> str:
    """The Markdown section (a minute or two: the design is most of it)."""
    say("identification: excitation design")
    design = idn.excitation()
    rand = random_conditions(design)
    median = float(np.median(rand))
    say("identification: experiments")
    true = _truth(PLANT)
    scale = np.maximum(np.abs(true), 1e-6 * np.abs(true).max())
    clean = idn.identify(idn.experiment(design.trajectory, PLANT, measurement=None,
                                        processing=None).data)  # fmt: skip
    m = idn.MeasurementModel()
    noisy = idn.identify(idn.experiment(design.trajectory, PLANT, measurement=m).data, PLANT)
    z = np.abs(noisy.theta - true) / noisy.std
    well = np.abs(noisy.std / scale) < 0.1  # relative standard deviation below 10 %
    bounds = _resolve_bounds(PLANT, None, np.pi / 2, None, idn.DDQ_MAX)
    other = idn.random_fourier(np.random.default_rng(5), 3, 10.0, bounds)
    val = idn.validate(
        noisy, idn.experiment(other, PLANT, measurement=idn.MeasurementModel(seed=7)).data
    )
    ratio = val.ratio_to_floor if val.ratio_to_floor is not None else np.full(6, np.nan)
    traj = design.trajectory
    fmt = ", ".join
    return (
        "### Beyond the report: identification of the base parameters\n\n"
        f"The excitation: {traj.harmonics} harmonics per joint, base period {traj.period:g} s, "
        "at rest at t = 0, within +-pi/2 of the home posture, 3.15 rad/s and "
        f"{idn.DDQ_MAX:g} rad/s^2, the wrist kept off the floor during the optimization and "
        "the whole period checked against self and floor collision (smallest distance "
        f"{design.min_clearance * 1e3:.1f} mm). Condition number of the stacked regressor "
        f"(36 base + 12 friction columns, SI units, {DENSE_SAMPLES} samples): optimized "
        f"{design.condition:.0f}; random trajectories of the same family, bounds and "
        f"collision check, seeds {RANDOM_SEEDS[0]}-{RANDOM_SEEDS[-1]}: median {median:.0f} "
        f"(range {min(rand):.0f}-{max(rand):.0f}), {median / design.condition:.1f}x the "
        "optimized one (goal: >= 10x).\n\n"
        "The plant: a 2 kg payload 5 cm beyond the flange, viscous and Coulomb friction on "
        "every joint; identified are the 36 base parameters and 12 friction terms.\n\n"
        "* Noise-free experiment (the plant's inverse dynamics along the excitation): largest "
        f"relative error {np.max(np.abs(clean.theta - true) / scale):.1e} (goal <= 1e-6).\n"
        "* With noise (18-bit encoders, white torque noise 0.3 N m on joints 1-3 and 0.05 N m "
        "on 4-6, logged at 500 Hz, 5 Hz zero-phase Butterworth, differentiated, decimated by "
        f"10; WLS): {np.mean(z <= 3):.0%} of the 48 estimates within 3 sigma of the truth, "
        f"{np.mean(z[well] <= 3):.0%} of the {int(well.sum())} well-excited ones (relative "
        "sigma < 10 %); residual noise per joint "
        f"{fmt(f'{s:.3f}' for s in noisy.sigma)} N m.\n"
        "* Validation on a second (random) trajectory: torque RMS per joint "
        f"{fmt(f'{x:.3f}' for x in val.rms)} N m, {fmt(f'{x:.3f}' for x in ratio)} times the "
        "noise floor (goal: within 5 %).\n"
    )
