"""scipy's stiff solvers with less Python around each step, their results unchanged bit for bit.

Of a 10 s run's wall time, scipy's wrappers around LAPACK and around its dense output cost
several times the plant's own dynamics. Here, for the dense (non-sparse) Jacobians of the
closed loop:

* BDF's LU factorization and solves call LAPACK's ``getrf`` / ``getrs`` directly, as
  ``scipy.linalg.lu_factor`` / ``lu_solve`` do, without their argument handling and batching
  wrappers, keeping their checks (a non-finite matrix or right-hand side raises the same
  ``ValueError``; a singular matrix warns the same ``LinAlgWarning``);
* BDF and LSODA call the closed loop's right-hand side without the base class's counting
  and ``asarray`` wrappers (it already returns a fresh float64 array);
* :func:`dense_states` evaluates the solver's own dense-output object of the last step
  without its per-call argument checks.

Each is the same arithmetic in the same order: a run's states are identical to scipy's
public path (the tests compare the two).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import BDF, LSODA
from scipy.linalg import LinAlgWarning
from scipy.linalg.lapack import dgetrf, dgetrs

from .._validation import all_finite

__all__ = ["dense_states", "make_solver"]

F64 = NDArray[np.float64]


def _check_finite(a: F64) -> None:
    """``asarray_chkfinite``'s check, at the cost of one sum when every entry is finite."""
    if not all_finite(a):
        raise ValueError("array must not contain infs or NaNs")


def _lu(A: F64) -> tuple[F64, Any]:
    """``scipy.linalg.lu_factor(A, overwrite_a=True)``."""
    _check_finite(A)
    lu, piv, info = dgetrf(A, overwrite_a=True)
    if info < 0:
        raise ValueError(f"illegal value in {-info}th argument of internal getrf (lu_factor)")
    if info > 0:
        warnings.warn(
            f"Diagonal number {info} is exactly zero. Singular matrix.",
            LinAlgWarning,
            stacklevel=2,
        )
    return lu, piv


def _solve_lu(LU: tuple[F64, Any], b: F64) -> F64:
    """``scipy.linalg.lu_solve(LU, b, overwrite_b=True)``."""
    _check_finite(b)
    x, info = dgetrs(LU[0], LU[1], b, overwrite_b=True)
    if info != 0:
        raise ValueError(f"illegal value in {-info}th argument of internal gesv|posv")
    return x


def make_solver(  # noqa: PLR0917 - scipy's own signature
    cls: type,
    fun: Callable[[float, F64], F64],
    t0: float,
    y0: F64,
    t_bound: float,
    rtol: float,
    atol: F64,
    jac: Callable[[float, F64], F64],
) -> Any:
    """``cls(fun, t0, y0, t_bound, rtol=rtol, atol=atol, jac=jac)``, trimmed (see the module).

    ``fun`` must return a fresh (n,) float64 array.
    """
    solver = cls(fun, t0, y0, t_bound, rtol=rtol, atol=atol, jac=jac)
    if isinstance(solver, BDF) and isinstance(solver.J, np.ndarray):

        def lu(A: F64) -> tuple[F64, Any]:
            solver.nlu += 1
            return _lu(A)

        solver.lu, solver.solve_lu, solver.fun = lu, _solve_lu, fun
    elif isinstance(solver, LSODA) and hasattr(getattr(solver, "_lsoda_solver", None), "f"):
        solver._lsoda_solver.f = fun  # what scipy's ode calls back from the Fortran
    # A scipy without these private attributes keeps its public path: slower, same states.
    return solver


def dense_states(solver: Any, t: F64) -> F64:
    """(m, n) the states of the solver's last step at the times ``t`` (m,) inside it."""
    if solver.t == solver.t_old:  # scipy's constant interpolant (never after a real step)
        return np.asarray(solver.dense_output()(t)).T
    impl = getattr(solver, "_dense_output_impl", None)
    if impl is None:  # a scipy without the private hook: its public, checked interpolant
        return np.asarray(solver.dense_output()(t)).T
    return impl()._call_impl(t).T
