"""Competing ride-service operators sharing the PV stations' chargers (issue 15).

``K >= 1`` operators, each with its own fleet, ride requests and ride
incentives, and one power utility (PUC) whose charge requests and charge
incentives face the combined response, share each station's free chargers:
a shared coupling constraint, so the slot game is a generalized Nash
equilibrium problem written with :mod:`gnep` objects.

- :mod:`~ridecharge.compete.instance` -- :class:`CompeteInstance` (one
  :class:`ridecharge.slot.SlotInstance` per operator and the free
  chargers), :func:`random_compete_instance`;
- :mod:`~ridecharge.compete.algorithm` -- the players' exact best
  responses (the operators' capacity-restricted lexicographic assignment,
  the PUC's combined canonical response) and the Gauss–Seidel / Jacobi
  iteration;
- :mod:`~ridecharge.compete.game` -- :func:`compete_game` (all players, a
  :class:`gnep.Game`) and :func:`operators_game` (the operators with the
  incentives fixed, the shared capacity as its ``shared_constraint``);
- :mod:`~ridecharge.compete.prices` -- capacity prices (each operator's LP
  duals with HiGHS) and the variational equilibrium's joint LP;
- :mod:`~ridecharge.compete.solve` -- :func:`solve_compete_slot`: both
  schemes, the fallback, :func:`gnep.verify` on both games, prices;
- :mod:`~ridecharge.compete.scenario` -- :class:`CompeteScenario`
  (operators as a TOML group) and :mod:`~ridecharge.compete.day` -- the
  simulated day of ``K`` fleets in lockstep.

With ``K = 1`` and unlimited chargers everything reduces to the
single-operator game of :mod:`ridecharge.slot` (tested: the same points,
statuses and sweeps; over a day, the same outputs as
:func:`ridecharge.simulation.simulate`).
"""

from __future__ import annotations

from ridecharge.compete.algorithm import (
    COMPETE_METHODS,
    combined_puc_response,
    joint_violation,
    operator_best_response,
    operator_cost,
)
from ridecharge.compete.game import compete_game, compete_unstack, compete_vector, operators_game
from ridecharge.compete.instance import CompeteInstance, random_compete_instance
from ridecharge.compete.prices import LPPoint, operator_prices, split_price, variational_point
from ridecharge.compete.solve import COMPETE_CERTIFICATES, CompeteSlotResult, solve_compete_slot

__all__ = [
    "COMPETE_CERTIFICATES",
    "COMPETE_METHODS",
    "CompeteInstance",
    "CompeteSlotResult",
    "LPPoint",
    "combined_puc_response",
    "compete_game",
    "compete_unstack",
    "compete_vector",
    "joint_violation",
    "operator_best_response",
    "operator_cost",
    "operator_prices",
    "operators_game",
    "random_compete_instance",
    "solve_compete_slot",
    "split_price",
    "variational_point",
]
