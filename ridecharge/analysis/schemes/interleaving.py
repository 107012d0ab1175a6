"""Jacobi cycles read as two interleaved Gauss–Seidel runs.

Jacobi versus Gauss–Seidel
--------------------------
The EVs' best response ``clip(w)`` does not depend on ``x``, so the game has
two effective blocks, the assignment ``x`` (RSP) and the charge incentives
``y`` (PUC). Undamped Jacobi from ``z(0) = (x(0), y(0))`` then splits into
two independent chains: ``x(0), y(1), x(2), y(3), ...`` is Gauss–Seidel with
the paper's order (PUC first) from ``x(0)``, and ``y(0), x(1), y(2), ...`` is
Gauss–Seidel with the RSP first from ``y(0)``. Jacobi iterate ``k`` takes its
blocks from the two runs::

    x_J(2n) = x_E(n),      y_J(2n) = y_O(n),
    x_J(2n+1) = x_O(n+1),  y_J(2n+1) = y_E(n+1)

(``E``: PUC first, ``O``: RSP first). If both runs converge to *different*
equilibria, Jacobi 2-cycles between points that mix their blocks: the cycle
is an artefact of the interleaving, not a sign that the game has no
equilibrium. :func:`interleaving_check` tests the identity on the solver's
iterates and classifies a Jacobi cycle (:data:`CYCLE_KINDS`). From the
SPEC's start ``x(0) = RSP(y(0))`` the RSP-first run reproduces ``x(0)`` in
its first step, so the two runs are the same run shifted by half a sweep:
undamped Jacobi then cannot produce an artefact 2-cycle, and each of its
cycles is a Gauss–Seidel cycle of half the length. Damping or a proximal
term couples the two chains (the new ``y`` depends on the old ``y``), and
the identity no longer holds.

:func:`crossed_start` gives a start off ``x(0) = RSP(y(0))``, from which the
two hidden Gauss–Seidel runs can differ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from gnep import SolveResult
    from ridecharge.slot import SlotInstance

__all__ = ["CYCLE_KINDS", "InterleavingCheck", "crossed_start", "interleaving_check"]

#: Kinds of a Jacobi cycle (:func:`interleaving_check`).
CYCLE_KINDS: tuple[str, ...] = ("none", "artefact", "inherited", "not-interleaved")


@dataclass(frozen=True)
class InterleavingCheck:
    """Whether a Jacobi run is the interleaving of two Gauss–Seidel runs.

    Attributes
    ----------
    kind : str
        ``"none"`` (Jacobi did not cycle); ``"artefact"`` (it cycles, its
        iterates are the interleaving, and both Gauss–Seidel runs converge:
        the cycle alternates blocks of two equilibria); ``"inherited"``
        (interleaving, and a Gauss–Seidel run cycles: the Jacobi cycle is a
        Gauss–Seidel cycle); ``"not-interleaved"`` (the identity fails,
        e.g. with damping).
    interleaved : bool
        Every Jacobi iterate ``z_J(k)`` has the blocks the identity of the
        module docstring gives (within ``tol``), so every state of a Jacobi
        cycle is made of Gauss–Seidel iterates of the two player orders.
    jacobi_status, puc_first_status, rsp_first_status : str
        Statuses of the three :func:`gnep.solve` runs.
    jacobi_cycle_length : int or None
        Period of the Jacobi cycle.
    distinct_limits : bool
        The two Gauss–Seidel runs end at different points.
    jacobi_nit : int
        Jacobi sweeps.
    """

    kind: str
    interleaved: bool
    jacobi_status: str
    puc_first_status: str
    rsp_first_status: str
    jacobi_cycle_length: int | None
    distinct_limits: bool
    jacobi_nit: int


def _iterate(result: SolveResult, n: int) -> np.ndarray:
    """Iterate ``n`` of a run, continued past its stop (constant or periodic)."""
    history = result.history
    last = len(history) - 1
    if n <= last:
        return history[n]
    if result.status == "cycle" and result.cycle_length:
        period = int(result.cycle_length)
        first = last - period
        return history[first + (n - first) % period]
    if result.status == "converged":
        return history[last]
    raise ValueError(f"iterate {n} is beyond a run that stopped with status {result.status!r}")


def interleaving_check(
    instance: SlotInstance,
    z0: np.ndarray | None = None,
    *,
    proximal: float = 0.0,
    damping: float = 1.0,
    maxiter: int = 50,
    tol: float = 1e-9,
    ev_player: bool = True,
) -> InterleavingCheck:
    """Test whether Jacobi on a slot is two interleaved Gauss–Seidel runs.

    Runs :func:`gnep.solve` on :func:`ridecharge.slot.slot_game` three times
    from the same start: Jacobi, Gauss–Seidel with the paper's order (PUC,
    EVs, RSP) and Gauss–Seidel with the RSP first (RSP, PUC, EVs), with the
    same proximal weight and damping on the incentive players, and checks the
    identity of the module docstring on every Jacobi iterate.

    Parameters
    ----------
    instance : ridecharge.slot.SlotInstance
        The slot (with at least one feasible pair).
    z0 : ndarray, optional
        Start in :func:`ridecharge.slot.slot_game`'s layout; default the
        SPEC's start ``(x(0) = RSP(y(0)), y(0) = (clip(w), 0))``.
    proximal, damping : float
        As in :func:`ridecharge.slot.solve_slot`.
    maxiter : int
        Sweeps of each run.
    tol : float
        Stop rule of the runs and tolerance of the block comparison
        (``tol * max(1, ||z||_inf)``).
    ev_player : bool
        As in :func:`ridecharge.slot.solve_slot` (``False``: autonomous
        fleet, no EV player).

    Returns
    -------
    InterleavingCheck

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If the slot has no feasible pair or ``z0`` has the wrong shape.
    """
    import gnep
    from ridecharge.slot import slot_game, slot_start, slot_vector

    game = slot_game(instance, ev_player=ev_player)
    names = list(game.names)
    if z0 is None:
        z0 = slot_vector(instance, *slot_start(instance, ev_player=ev_player),
                         ev_player=ev_player)  # fmt: skip
    incentive = [name != "rsp" for name in names]
    start = z0

    def run(method: str, order: Sequence[int] | None = None) -> SolveResult:
        return gnep.solve(game, start, method, tol=tol, maxiter=maxiter, order=order,
                          proximal=[proximal if flag else 0.0 for flag in incentive],
                          damping=[damping if flag else 1.0 for flag in incentive],
                          keep_history=True)  # fmt: skip

    jac = run("jacobi")
    even = run("gauss-seidel", [names.index(n) for n in ("puc", "evs", "rsp") if n in names])
    odd = run("gauss-seidel", [names.index(n) for n in ("rsp", "puc", "evs") if n in names])
    xs = game.slices[names.index("rsp")]
    is_x = np.zeros(game.n, dtype=bool)
    is_x[xs] = True

    def close(a: np.ndarray, b: np.ndarray) -> bool:
        return bool(np.max(np.abs(a - b), initial=0.0) <= tol * max(1.0, float(np.max(
            np.abs(a), initial=0.0))))  # fmt: skip

    interleaved = True
    for k, z in enumerate(jac.history):
        n = k // 2
        if k % 2 == 0:
            x_from, y_from = _iterate(even, n), _iterate(odd, n)
        else:
            x_from, y_from = _iterate(odd, n + 1), _iterate(even, n + 1)
        if not (close(z[is_x], x_from[is_x]) and close(z[~is_x], y_from[~is_x])):
            interleaved = False
            break
    distinct = not close(even.z, odd.z)
    if jac.status != "cycle":
        kind = "none"
    elif not interleaved:
        kind = "not-interleaved"
    elif even.status == "converged" and odd.status == "converged":
        kind = "artefact"
    else:
        kind = "inherited"
    return InterleavingCheck(kind, interleaved, jac.status, even.status, odd.status,
                             jac.cycle_length, distinct, jac.nit)  # fmt: skip


def crossed_start(instance: SlotInstance) -> np.ndarray:
    """A start that is not ``x(0) = RSP(y(0))``: ``x(0)`` answers charge incentives ``l_max``.

    ``y(0)`` is the SPEC's ``(clip(w), 0)``; ``x(0)`` is the RSP's best
    response to ``(clip(w), l_max)`` on every charge pair (it favours the
    charge requests). From such a start the two Gauss–Seidel runs hidden in
    Jacobi can differ (:func:`interleaving_check`).

    Parameters
    ----------
    instance : ridecharge.slot.SlotInstance
        The slot (with at least one feasible pair).

    Returns
    -------
    ndarray
        The start in :func:`ridecharge.slot.slot_game`'s layout.
    """
    from ridecharge.slot import slot_game, slot_start, slot_vector

    request_ev, y_ride, y_charge = slot_start(instance)
    game = slot_game(instance)
    names = list(game.names)
    z = slot_vector(instance, request_ev, y_ride, y_charge)
    if "puc" not in names:
        return z
    favour = game.with_block(z, names.index("puc"),
                             np.full(game.players[names.index("puc")].size,
                                     instance.charge_bounds[1]))  # fmt: skip
    rsp = names.index("rsp")
    return game.with_block(z, rsp, game.best_response(rsp, favour).v)
