"""Input that numpy would silently reinterpret is refused with a UR5Error naming the input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import ur5core
from ur5core.errors import ShapeError


@pytest.mark.parametrize(
    ("bad", "words"),
    [
        (np.full(6, 1 + 1j), "complex"),  # numpy would keep the real part, with a warning
        ([0.1, 0.2, 0.3, 0.4, 0.5, 0.6 + 1e-3j], "complex"),
        ([None] * 6, "None"),  # numpy would make these NaN ("6 entries are NaN or inf")
        (["0.1"] * 6, "<U3"),  # numpy would parse the strings
        ([[0.0] * 6, [0.0] * 5], "inhomogeneous"),
    ],
)
def test_reinterpreted_input_is_refused_with_what_was_expected(
    robot: ur5core.UR5, bad: object, words: str
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy warning instead of the error
        for call in (robot.fk, robot.jacobian, robot.mass_matrix, robot.singularity):
            with pytest.raises(ShapeError, match="q must be a real numeric array") as info:
                call(bad)
            assert words in str(info.value)


def test_a_non_finite_input_counts_its_bad_entries(robot: ur5core.UR5) -> None:
    q = np.zeros((2, 6))
    q[0, 1], q[1, 4], q[1, 5] = np.nan, np.inf, -np.inf
    with pytest.raises(
        ur5core.NonFiniteError, match="q must be finite, but 3 entries are NaN or inf"
    ):
        robot.fk(q)


def test_integer_and_boolean_arrays_are_numbers(robot: ur5core.UR5) -> None:
    np.testing.assert_array_equal(robot.fk(np.zeros(6, dtype=int)), robot.fk(np.zeros(6)))
    np.testing.assert_array_equal(robot.fk([True] * 6), robot.fk(np.ones(6)))
