"""Scenario: every parameter of one simulated run, frozen, validated, TOML round trip.

A :class:`Scenario` holds everything :func:`ridecharge.simulation.simulate` needs
apart from the demand and the PV profile arrays (which default to the embedded
synthetic day and the paper's weather preset). It is built from five nested,
frozen parameter groups -- :class:`FleetParams`, :class:`ChargingParams`,
:class:`StationParams`, :class:`IncentiveSchedule` and :class:`InputParams`
(described in :mod:`ridecharge.scenario.groups`) -- plus the top-level run
settings.

Default values are the authors' (SPEC "The case study"); :func:`paper_scenario`
is the named preset. Indices are 0-based: the paper's area ``k`` is index
``k - 1`` (stations at areas 3, 5, 8, 9 are indices 2, 4, 7, 8).

Decisions recorded here (the integrator fixed them; see also
:mod:`ridecharge.simulation`):

- Window: absolute minutes ``[start_minute, end_minute)`` with minute 0 =
  00:00 of day 0. The default 360..1455 runs 06:00 to 24:15 as the paper's
  figures do; minute-of-day values outside 06:00-24:00 use the night values
  of the schedules (so 24:00-24:15 and multi-day nights are "night").
- ``grid_charge_when_low``: an idle EV whose SOC is below the low threshold
  stops and charges from the grid where it is, to full. ``None`` means the
  case default: on for ``bau`` only. SPEC describes it for BAU; in case 1/2
  low EVs rely on charge requests (our reading of the authors' runs).
- ``fast_charging`` switches the per-minute charge to
  ``fast_charge_kwh_per_min`` (1.15) and the charger power of the surplus
  rule to ``fast_charger_kw`` (69 kW).
- ``demand_seed``: the embedded synthetic day is generated with this seed,
  independent of ``seed``, so Monte Carlo seeds vary SOC, bids, gates and
  bounds over the same demand day, as the paper's 100 seeds share one TLC
  day. ``demand_from_seed=True`` draws it from the run's seed sequence.
- ``redispatch_declined`` (compliance < 1): a ride declined by its assigned
  EV is offered once more in the next minute instead of being missed.

Keyword overrides (``paper_scenario(..., **overrides)`` and
:meth:`Scenario.replace`) accept top-level field names, nested names written
``group__field`` (``fleet__n_evs=135``) and, when unambiguous, a nested
field's bare name (``n_evs=135``, ``fast_charging=True``).

Where things live
-----------------
- :mod:`ridecharge.scenario.core` -- the :class:`Scenario` dataclass (the
  top-level settings, their checks, the derived properties, ``replace``);
- :mod:`ridecharge.scenario.groups` -- the nested parameter groups
  (:class:`FleetParams`, :class:`ChargingParams`, :class:`StationParams`,
  :class:`IncentiveSchedule`, :class:`InputParams`);
- :mod:`ridecharge.scenario.choices` -- the accepted values of the string
  options (:data:`CASES`, :data:`WEATHERS`, ...);
- :mod:`ridecharge.scenario.presets` -- :func:`paper_scenario`,
  :data:`AUTHORS_CODE`, :func:`authors_code_scenario`;
- :mod:`ridecharge.scenario.serialize` -- dict and TOML conversion (area
  labels ``1..n`` in files), behind ``Scenario.to_toml``/``from_toml``.

Every public name is importable from ``ridecharge.scenario`` itself.
"""

from __future__ import annotations

from ridecharge.scenario.choices import (
    CASES,
    CERTIFICATES,
    INITIAL_SOC,
    PUC_LOSSES,
    RSP_VARIANTS,
    SAMPLING,
    SHARING_RULES,
    SLOT_METHODS,
    SLOT_STARTS,
    TIE_BREAKS,
    WEATHERS,
)
from ridecharge.scenario.core import Scenario
from ridecharge.scenario.groups import (
    PARAMETER_GROUPS,
    ChargingParams,
    FleetParams,
    IncentiveSchedule,
    InputParams,
    StationParams,
)
from ridecharge.scenario.presets import AUTHORS_CODE, authors_code_scenario, paper_scenario

__all__ = [
    "AUTHORS_CODE",
    "CASES",
    "CERTIFICATES",
    "INITIAL_SOC",
    "PARAMETER_GROUPS",
    "PUC_LOSSES",
    "RSP_VARIANTS",
    "SAMPLING",
    "SHARING_RULES",
    "SLOT_METHODS",
    "SLOT_STARTS",
    "TIE_BREAKS",
    "WEATHERS",
    "ChargingParams",
    "FleetParams",
    "IncentiveSchedule",
    "InputParams",
    "Scenario",
    "StationParams",
    "authors_code_scenario",
    "paper_scenario",
]
