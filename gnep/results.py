"""Result objects of :func:`gnep.solve` (scipy-like names, frozen).

Statuses
--------
:data:`STATUSES` lists the values of :attr:`SolveResult.status`; this table
is the one place they are defined (``docs/schemes.md`` repeats it for
readers of the site).

==============  ==========================================================
status          meaning (``r``: fixed-point residual, ``step``: last step,
                both per player block relative to the block's scale;
                see :mod:`gnep.solvers`)
==============  ==========================================================
``converged``   ``step <= tol`` and ``r <= tol``: every player's plain best
                response at ``z`` is within ``tol`` of its block
``maxiter``     the iteration budget ran out (``r`` still above ``tol``)
``cycle``       ``z`` repeated an earlier, non-previous iterate while ``r``
                stayed above ``tol`` and was not falling fast enough to
                reach it (``cycle_length`` is the period)
``stalled``     the steps became tiny (``step <= tol``) while ``r`` stayed
                above ``tol`` (e.g. a huge proximal weight, tiny damping)
``diverged``    the iterate overflowed or a block grew beyond
                ``DIVERGENCE_GROWTH`` times its scale at ``z0``
``failed``      a best response failed: solver failure, an empty feasible
                set, an unbounded or inaccurate best response (``message``
                names the player)
``stopped``     the user's callback asked to stop
==============  ==========================================================

:data:`FAILURE_STATUSES` are those for which ``raise_on_failure=True``
raises :class:`~gnep.exceptions.ConvergenceError`.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .multipliers import PlayerMultipliers

__all__ = ["FAILURE_STATUSES", "STATUSES", "SolveResult"]

#: Valid values of :attr:`SolveResult.status` (the table in the module docstring).
STATUSES: tuple[str, ...] = (
    "converged", "maxiter", "cycle", "stalled", "diverged", "failed", "stopped"
)

#: Statuses for which ``solve(..., raise_on_failure=True)`` raises ConvergenceError.
FAILURE_STATUSES: tuple[str, ...] = ("maxiter", "cycle", "stalled", "diverged", "failed")


def _jsonable(obj: Any) -> Any:
    """numpy arrays -> lists, numpy scalars -> Python, non-finite floats -> None (for JSON)."""
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return obj


def _frozen_array(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class SolveResult:
    """Outcome of a best-response iteration.

    Attributes
    ----------
    z : numpy.ndarray
        Last iterate, the stacked vector of all players' variables (read-only).
    converged : bool
        True if and only if ``status == "converged"``: the fixed-point
        residual is within ``tol``. It is not a certificate (the best
        responses may be local, the tolerance loose); use
        :func:`gnep.verify` to check that ``z`` is an equilibrium.
    status : str
        One of :data:`STATUSES` (see the table there).
    message : str
        Human-readable explanation of ``status``.
    nit : int
        Number of completed iterations (sweeps over all players).
    history : tuple of numpy.ndarray
        Iterates ``z_0, z_1, ..., z_nit`` (empty if ``keep_history=False``).
    cycle_length : int or None
        Period of the detected cycle when ``status == "cycle"``, else None.
    method : str
        The method that produced the result (``"gauss-seidel"``, ``"jacobi"``).
    best_response_calls : int
        Number of best-response problems solved (sweeps and residuals; a
        response needed twice at the same point is solved once).
    residual : float
        Fixed-point residual at ``z``: ``max_i ||z_i - BR_i(z)||_inf / s_i``
        with plain best responses (no proximal term, no damping) and block
        scales ``s_i`` [dimensionless]; NaN if it could not be evaluated at
        the returned ``z`` (a failure or an overflow there), inf if a
        player's set is empty at ``z``.
    residuals : numpy.ndarray
        The residual at ``z_0, ..., z_nit`` (each with the scales known at
        that iteration) [dimensionless].
    player_residuals : numpy.ndarray, shape (n_players,)
        The residual of each player's block at ``z`` [dimensionless].
    scale : numpy.ndarray, shape (n_players,)
        The block scales ``s_i`` [the units of each player's variables].
    multipliers : tuple of PlayerMultipliers or None
        Each player's KKT multipliers at ``z`` when the method computes them
        and converged (the exact LQ solver and the semismooth Newton method:
        :meth:`gnep.lq.LQResult.to_solve_result`,
        :meth:`gnep.kkt.KKTResult.to_solve_result`); None for the
        best-response schemes, which compute none, and for a failed run.
        Shared prices are in each player's cost units (:mod:`gnep.multipliers`).
    """

    z: np.ndarray
    converged: bool
    status: str
    message: str
    nit: int
    history: tuple[np.ndarray, ...] = field(default=(), repr=False)
    cycle_length: int | None = None
    method: str = ""
    best_response_calls: int = 0
    residual: float = float("nan")
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    player_residuals: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    scale: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    multipliers: tuple[PlayerMultipliers, ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(
                f"status={self.status!r} is not valid; use one of {', '.join(STATUSES)}"
            )
        if bool(self.converged) != (self.status == "converged"):
            raise ValueError(
                f"converged={self.converged!r} contradicts status={self.status!r}; "
                "converged must be True exactly when status == 'converged'"
            )
        if self.nit < 0:
            raise ValueError(f"nit={self.nit!r} must be >= 0")
        if self.status == "cycle":
            if self.cycle_length is None or self.cycle_length < 2:
                raise ValueError(
                    f"cycle_length={self.cycle_length!r}: a cycle has length >= 2"
                )
        elif self.cycle_length is not None:
            raise ValueError(
                f"cycle_length={self.cycle_length!r} given but status={self.status!r}; "
                "cycle_length is only set when status == 'cycle'"
            )
        if self.multipliers is not None:
            mult = tuple(self.multipliers)
            if not all(isinstance(m, PlayerMultipliers) for m in mult):
                raise ValueError(
                    "multipliers must be None or a tuple of gnep.PlayerMultipliers (one per "
                    f"player); got {[type(m).__name__ for m in mult]}"
                )
            object.__setattr__(self, "multipliers", mult)
        object.__setattr__(self, "z", _frozen_array(self.z))
        object.__setattr__(self, "history", tuple(_frozen_array(h) for h in self.history))
        object.__setattr__(self, "residual", float(self.residual))
        for name in ("residuals", "player_residuals", "scale"):
            object.__setattr__(self, name, _frozen_array(np.atleast_1d(getattr(self, name))))

    @property
    def success(self) -> bool:
        """Alias of :attr:`converged` (scipy's name)."""
        return self.converged

    def _repr_html_(self) -> str:
        """A small HTML table for notebooks (status, residual, iterate)."""
        rows = [
            ("status", self.status),
            ("message", self.message),
            ("method", self.method),
            ("nit", str(self.nit)),
            ("fixed-point residual", f"{self.residual:.3g}"),
            ("best-response calls", str(self.best_response_calls)),
        ]
        if self.cycle_length is not None:
            rows.append(("cycle length", str(self.cycle_length)))
        if self.player_residuals.size:
            rows.append(
                ("residual per player", ", ".join(f"{r:.3g}" for r in self.player_residuals))
            )
        if self.multipliers is not None:
            rows.append(("shared prices per player", "; ".join(
                f"{m.name}: " + (", ".join(f"{v:.4g}" for v in m.shared) or "none")
                for m in self.multipliers)))
        with np.printoptions(precision=6, threshold=20):
            rows.append(("z", np.array2string(self.z)))
        body = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
            f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
            for k, v in rows
        )
        return f"<table><caption>SolveResult</caption>{body}</table>"
