"""The accepted values of every string-valued scenario option.

Each tuple lists the choices of one option, in the order the documentation
and the ``ridecharge`` command show them; the dataclasses of
:mod:`ridecharge.scenario.groups` and :mod:`ridecharge.scenario.core` reject
anything else with a message that lists them.
"""

from __future__ import annotations

__all__ = [
    "CASES",
    "CERTIFICATES",
    "INITIAL_SOC",
    "PUC_LOSSES",
    "RSP_VARIANTS",
    "SAMPLING",
    "SHARING_RULES",
    "SLOT_METHODS",
    "SLOT_STARTS",
    "TIE_BREAKS",
    "WEATHERS",
]

#: Simulation cases: business as usual, fossil-fuel fleet, paper case 1 and 2.
CASES: tuple[str, ...] = ("bau", "fossil", "case1", "case2")
#: Weather presets of :func:`ridecharge.pv.paper_profile` (kept in sync by a test).
WEATHERS: tuple[str, ...] = ("sunny", "cloudy_am", "cloudy_pm")
#: Initial SOC modes: uniform in ``[initial_soc_min_kwh, capacity]`` or all full.
INITIAL_SOC: tuple[str, ...] = ("uniform", "full")
#: Ride-sharing pickup rules (see :func:`ridecharge.fleet.sharing_pickup`).
SHARING_RULES: tuple[str, ...] = ("detour", "first_half", "authors")
#: Tie-breaking among equal-cost assignments (``tie_break``): the EV with the
#: lowest index, or a seeded random order of the candidate EVs.
TIE_BREAKS: tuple[str, ...] = ("index", "random")
#: Best-response schemes of the per-slot game (``slot_method``).
SLOT_METHODS: tuple[str, ...] = ("gauss-seidel", "jacobi")
#: Per-slot certificates (``certificate``): Nikaido--Isoda gap, merit, none.
CERTIFICATES: tuple[str, ...] = ("ni", "merit", "none")
#: PUC objectives of :func:`ridecharge.slot.solve_slot` (``puc_loss``).
PUC_LOSSES: tuple[str, ...] = ("squared", "linear")
#: Start points of Algorithm 1 (``slot_start``).
SLOT_STARTS: tuple[str, ...] = ("best-response", "uniform")
#: RSP assignment formulations (``rsp_variant``).
RSP_VARIANTS: tuple[str, ...] = ("lexicographic", "padded-1e5")
#: Sub-sampling rules of a TLC demand file (``inputs.sampling``; the same as
#: :data:`ridecharge.demand.SAMPLING_METHODS`, kept in sync by a test).
SAMPLING: tuple[str, ...] = ("bernoulli", "paper-rounding")
