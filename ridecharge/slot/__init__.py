"""The paper's three-player game at one time slot, Algorithm 1 and its certificates.

At each minute the ride-service provider (RSP) assigns available EVs to ride
and charge requests, the EV fleet bids ride incentives and the power utility
(PUC) bids charge incentives (paper, Methods; SPEC "The per-slot game").
The package holds, by responsibility,

- :mod:`~ridecharge.slot.instance` -- :class:`SlotInstance`, one slot's
  data as arrays (validated), and :func:`random_slot_instance`, random
  instances for tests and benchmarks;
- :mod:`~ridecharge.slot.algorithm` -- :func:`solve_slot`: Algorithm 1
  (Gauss–Seidel best responses, or the Jacobi variant) on a fast path of
  closed forms plus one linear assignment per sweep, with a certificate
  per solve (Nikaido–Isoda gap with each player's gain; Fukushima's merit
  on request), and :func:`slot_start`, its start point;
- :mod:`~ridecharge.slot.certificates` -- :func:`slot_ni_gap` and
  :func:`slot_merit`: the two certificates for any point, per player
  (:class:`SlotGap`, :class:`SlotMerit`; the merit is one Clarabel QP per
  block; a cached cvxpy variant and the generic
  :func:`gnep.regularized_gap` are available for checking);
- :mod:`~ridecharge.slot.projections` -- the merit's exact projection QPs
  (assignment polytope by EV classes and a working set, the PUC's set in
  closed form, a cached cvxpy variant);
- :mod:`~ridecharge.slot.dual` -- the RSP block's merit bounded from above
  by assignment duals (Bellman-Ford potentials, no QP): the merit's fast
  path when the point's assignment is optimal;
- :mod:`~ridecharge.slot.adapter` -- :func:`slot_game`: the same game as a
  :class:`gnep.Game` (three players ``rsp``, ``evs``, ``puc``) so that the
  generic solvers and verifiers of :mod:`gnep` apply, and the generic
  backend ``solve_slot(..., backend="gnep")`` that runs :func:`gnep.solve`
  on it; the fast path is tested against both;
- :mod:`~ridecharge.slot.vector` -- :func:`slot_vector`,
  :func:`slot_unstack`: the conversion between arrays and the game's
  stacked vector.

Every public name is importable from :mod:`ridecharge.slot` itself.

Variables of the game
---------------------
Only *feasible* pairs carry variables: the RSP's ``x`` (relaxed to
``x >= 0``, row sums ``<= 1``, column sums ``<= 1``), the EVs' ride
incentives ``y_R`` and the PUC's charge incentives ``y_C``, each a vector
over the feasible ride / charge pairs in row-major ``(EV, request)`` order.
Infeasible pairs are never assigned; keeping them out of the variable
vector keeps big constants out of the merit (SPEC, "Subtleties").
:class:`SlotResult` reports full ``(m, p + q)`` matrices: on infeasible
pairs ``x = 0``, ``y_R = clip(w)`` (the EVs' best response, which does not
depend on ``x``) and ``y_C = clip(0, l_min, l_max)``.

The RSP's cost in the game is ``sum_feasible (c_ij - y_ij - M) x_ij``:
the padded assignment cost of :mod:`ridecharge.assignment` (an unserved
request costs ``M``) minus a constant. ``M`` is
:attr:`SlotInstance.big_m`, computed from the cost range and the incentive
bounds so that the objective is lexicographic for every admissible ``y``.

Units: costs ``c, d`` in hops (the paper's cost units), incentives and
``L_s``, ``b_min/max`` in the same monetary unit [USD].
"""

from __future__ import annotations

from ridecharge.slot.adapter import slot_game
from ridecharge.slot.algorithm import (
    BACKENDS,
    CERTIFICATES,
    METHODS,
    PUC_LOSSES,
    RSP_VARIANTS,
    STARTS,
    SlotResult,
    slot_start,
    solve_slot,
)

# private, reached through the package by tests that compare the two loops
from ridecharge.slot.algorithm import _algorithm1 as _algorithm1
from ridecharge.slot.algorithm import _variant_run as _variant_run
from ridecharge.slot.certificates import (
    MERIT_SOLVERS,
    SlotGap,
    SlotMerit,
    slot_merit,
    slot_ni_gap,
)
from ridecharge.slot.instance import SlotInstance, random_slot_instance
from ridecharge.slot.vector import slot_unstack, slot_vector

__all__ = [
    "BACKENDS",
    "CERTIFICATES",
    "MERIT_SOLVERS",
    "METHODS",
    "PUC_LOSSES",
    "RSP_VARIANTS",
    "STARTS",
    "SlotGap",
    "SlotInstance",
    "SlotMerit",
    "SlotResult",
    "random_slot_instance",
    "slot_game",
    "slot_merit",
    "slot_ni_gap",
    "slot_start",
    "slot_unstack",
    "slot_vector",
    "solve_slot",
]
