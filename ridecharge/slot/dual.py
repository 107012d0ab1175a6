"""A certified upper bound on the RSP block's merit from assignment duals (no QP).

The RSP block of the slot's merit (:func:`ridecharge.slot.slot_merit`) is
Fukushima's regularized gap of a *linear* cost over the assignment polytope
``X = {h >= 0, row sums <= 1, column sums <= 1}`` (feasible pairs only):

    u_x(z) = max_{w in X} <F, x - w> - 1/2 ||x - w||^2,

with ``F = c - y - M`` on the feasible pairs. Its exact value needs the
projection of ``x - F`` onto ``X``, a QP over every pair (the expensive part
of the merit at city scale). Lagrangian duality bounds it without the QP:
for any multipliers ``lambda >= 0`` of the rows (EVs) and ``mu >= 0`` of the
columns (requests), with ``a_ij = lambda_i + mu_j``,

    u_x(z) <= U(lambda, mu) = sum_ij psi_ij + sum_i lambda_i (1 - r_i)
                              + sum_j mu_j (1 - c_j),

where ``r, c`` are the row and column sums of ``x`` and, per pair, with
``t = -(F_ij + a_ij)``: ``psi = t^2 / 2`` if ``x_ij + t >= 0``, else
``psi = -x_ij t - x_ij^2 / 2`` (the pair's term of the Lagrangian maximized
over ``w_ij >= 0``, minus ``a_ij x_ij``). Every term is ``>= 0`` for ``x``
in ``X``, so the sum has no cancellation. ``U = 0`` exactly when ``x`` is
an optimal assignment of the linear program ``min <F, x>`` over ``X`` and
``(lambda, mu)`` its optimal duals; then ``x`` is its own projection and the
block's merit is 0.

:func:`assignment_potentials` finds such duals for an integral ``x`` by
Bellman-Ford on the assignment's residual graph (the potentials of the
complementary-slackness conditions ``lambda_i + mu_j >= -F_ij``, with
equality on assigned pairs and zero multipliers on unassigned EVs and
requests); a few sweeps at city scale. :func:`rsp_merit_bound` evaluates
``U``. The bound is valid for *any* nonnegative multipliers, so an
inaccurate or failed potential computation can only give a larger ``U``
(then :func:`~ridecharge.slot.slot_merit` falls back to the exact
projection), never a false certificate.
"""

from __future__ import annotations

import numpy as np

__all__ = ["assignment_potentials", "rsp_merit_bound"]


def assignment_potentials(
    evs: np.ndarray, requests: np.ndarray, F: np.ndarray, x: np.ndarray, n_evs: int,
    n_requests: int, *, max_sweeps: int | None = None,
) -> tuple[np.ndarray, np.ndarray, int, bool] | None:
    """Dual multipliers of an integral assignment by Bellman-Ford on its residual graph.

    Parameters
    ----------
    evs, requests : ndarray of int, shape (k,)
        Row (EV) and column (request) of each feasible pair.
    F : ndarray, shape (k,)
        Cost of each pair in ``min <F, x>`` over ``X`` [cost units].
    x : ndarray, shape (k,)
        The assignment, 0 or 1 per pair, at most one 1 per row and column.
    n_evs, n_requests : int
        Numbers of rows and columns.
    max_sweeps : int, optional
        Cap on the relaxation sweeps (default ``n_evs + n_requests + 2``,
        enough for shortest paths on the graph when no negative cycle
        exists, that is when ``x`` is optimal).

    Returns
    -------
    (lambda, mu, sweeps, settled) or None
        Multipliers ``>= 0`` per row and column, the sweeps run and whether
        the distances settled (if not, ``x`` is not optimal or round-off
        cycles; the multipliers are still valid inputs of
        :func:`rsp_merit_bound`, only a weaker bound). ``None`` when ``x``
        is not an integral assignment.

    Notes
    -----
    Potentials ``pi`` with ``lambda_i = pi_i`` and ``mu_j = -pi_j`` must
    satisfy ``pi_j <= pi_i + F_ij`` (every pair), ``pi_i <= pi_j - F_ij``
    (assigned pairs), ``pi_i >= 0 >= pi_j`` and ``pi = 0`` at unassigned
    rows and columns: difference constraints, solved by shortest paths from
    a root joined to the unassigned rows and to every column. Each sweep
    relaxes every pair once (an unbuffered minimum per column) and each
    assigned row from its column.
    """
    if x.size == 0:
        return np.zeros(n_evs), np.zeros(n_requests), 0, True
    if np.any((x != 0.0) & (x != 1.0)):
        return None
    assigned = x == 1.0
    row_mate = np.full(n_evs, -1, dtype=np.int64)
    row_mate[evs[assigned]] = requests[assigned]
    if np.count_nonzero(row_mate >= 0) != np.count_nonzero(assigned) or np.unique(
            requests[assigned]).size != np.count_nonzero(assigned):
        return None  # two assigned pairs share a row or a column
    mate_cost = np.zeros(n_evs)
    mate_cost[evs[assigned]] = F[assigned]
    matched = row_mate >= 0
    d_row = np.where(matched, np.inf, 0.0)
    d_col = np.zeros(n_requests)
    # round-off cycles of weight ~0 must not relax forever
    eps = 1e-12 * max(1.0, float(np.abs(F).max()))
    cap = n_evs + n_requests + 2 if max_sweeps is None else int(max_sweeps)
    settled = False
    sweeps = 0
    while sweeps < cap:
        sweeps += 1
        new_col = d_col.copy()
        np.minimum.at(new_col, requests, d_row[evs] + F)
        new_row = np.where(matched, np.minimum(d_row, new_col[row_mate] - mate_cost), 0.0)
        moved = bool(np.any(new_col < d_col - eps) or np.any(new_row < d_row - eps))
        d_col, d_row = new_col, new_row
        if not moved:
            settled = True
            break
    lam = np.maximum(np.where(np.isfinite(d_row), d_row, 0.0), 0.0)
    mu = np.maximum(-d_col, 0.0)
    return lam, mu, sweeps, settled


def rsp_merit_bound(
    evs: np.ndarray, requests: np.ndarray, F: np.ndarray, x: np.ndarray, lam: np.ndarray,
    mu: np.ndarray,
) -> float:
    """The Lagrangian upper bound ``U(lambda, mu)`` on the RSP block's merit (module docstring).

    Parameters
    ----------
    evs, requests : ndarray of int, shape (k,)
        Row and column of each feasible pair.
    F : ndarray, shape (k,)
        The RSP's pseudo-gradient on the pairs [cost units].
    x : ndarray, shape (k,)
        The point's assignment block (any point; for ``x`` in ``X`` every
        term is nonnegative).
    lam, mu : ndarray
        Multipliers ``>= 0`` of the rows and the columns.

    Returns
    -------
    float
        ``U >= u_x(z)`` [cost units squared, as the merit].

    Raises
    ------
    ValueError
        If a multiplier is negative or not finite (the bound needs ``>= 0``).
    """
    if (lam.size and not (np.all(np.isfinite(lam)) and lam.min() >= 0.0)) or (
            mu.size and not (np.all(np.isfinite(mu)) and mu.min() >= 0.0)):
        raise ValueError("rsp_merit_bound: the multipliers must be finite and >= 0")
    a = lam[evs] + mu[requests]
    t = -(F + a)
    psi = np.where(x + t >= 0.0, 0.5 * t * t, -x * t - 0.5 * x * x)
    rows = np.bincount(evs, weights=x, minlength=lam.size)
    cols = np.bincount(requests, weights=x, minlength=mu.size)
    # pairwise sums (not BLAS dots): exact enough and never slowed by BLAS threads
    return float(np.add.reduce(psi) + np.add.reduce(lam * (1.0 - rows))
                 + np.add.reduce(mu * (1.0 - cols)))
