"""City-scale scenarios: generated networks, stations, demand and fleets.

The paper stops at 100 EVs on 9 areas. This module generates scenarios of
any size with the paper's rules unchanged (radii, thresholds, incentive
schedules, charge-request rule) and runs them with the ordinary
:func:`ridecharge.simulation.simulate` machinery:

- a network of ``N`` areas: a ``rows x cols`` grid
  (:func:`ridecharge.network.grid_network`) or a connected random geometric
  graph (:func:`ridecharge.network.random_geometric_network`);
- PV charging facilities in a fraction of the areas (paper: 4 of 9; the
  reference scale scenario: 10 % of a 10 x 10 grid), placed greedily to
  cover as many areas as possible within the station radius (or at random),
  with the paper's number of 25 kW PV stations per EV (39 per 100 EVs) split
  evenly over the facilities;
- ``R`` ride requests per 06:00-24:00 day from
  :func:`ridecharge.demand.synthetic_day` (its time-of-day shape is generic;
  on a network other than the paper's its OD model is the gravity part with
  equal area weights and the default hop decay);
- ``M`` EVs, spread evenly over the areas at the start (as in the paper).

:func:`scale_scenario` turns a :class:`ScaleConfig` into a
:class:`ScaleScenario` (``scenario`` + ``network`` + ``demand`` + ``pv``);
:meth:`ScaleScenario.run` simulates it and returns a :class:`ScaleRun`.

What a :class:`~ridecharge.scenario.Scenario` cannot hold (yet)
---------------------------------------------------------------
A scenario holds a custom network (``network_edges``) and custom stations
(``stations``), and :func:`~ridecharge.simulation.simulate` rebuilds the same
:class:`~ridecharge.network.Network` from them. It has no field for the
number of requests per day of its embedded synthetic demand (it always
draws the paper's 2 480), so the demand is generated here and passed as
``demand=``.

Certificates at scale
---------------------
Every solved slot keeps its Nikaido–Isoda certificate (``certificate="ni"``,
as in the paper preset) and, in :meth:`ScaleScenario.run`, the Fukushima
merit of the dispatched point: on *every* slot, never a sample. Its time is
measured apart (:attr:`ScaleRun.merit_seconds`). The per-slot iteration
history is kept as summaries (:func:`iteration_summary`: sweeps, statuses,
gaps), not as vectors. The realistic reference city is
:func:`ridecharge.city.city_scenario`.

Cost at scale
-------------
A slot's arrays are ``m x (p + q)``. The simulation keeps only EVs with a
feasible pair (found before any such array is built) and, from 100 000
entries on, reduces the slot exactly: copies of an idle EV beyond the
requests they could serve, and a station's charge requests beyond the EVs
that could take them, leave the game (``reduce_slots``). At 10 000 EVs
unreduced slots reach ``6 000 x 2 700`` entries (16 million); reduced, the
largest has about 1.5 million and the median slot about 150-300 EVs and at
most 350 charge requests (``benchmarks/bench_scale.py``; "## City scale" in
``benchmarks/RESULTS.md``).

Examples
--------
>>> problem = scale_scenario(ScaleConfig(n_evs=200, requests_per_day=5000,
...                                      grid_rows=5, grid_cols=5),
...                          start_minute=600, end_minute=630)
>>> run = problem.run()
>>> int(run.result.series["n_idle"].iloc[0] + run.result.series["n_riding"].iloc[0]
...     + run.result.series["n_charging"].iloc[0])
200
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from gnep.exceptions import InvalidInputError
from ridecharge.demand import Demand, synthetic_day, synthetic_od_matrix
from ridecharge.network import Network, grid_network, random_geometric_network
from ridecharge.scenario import Scenario, StationParams, paper_scenario

__all__ = [
    "NETWORK_KINDS",
    "PAPER_STATIONS_PER_EV",
    "STATION_PLACEMENTS",
    "ScaleConfig",
    "ScaleRun",
    "ScaleScenario",
    "calibrate_hop_decay",
    "fleet_invariant_violations",
    "iteration_summary",
    "mean_trip_hops",
    "place_stations",
    "scale_scenario",
]

#: Network generators of :class:`ScaleConfig`.
NETWORK_KINDS: tuple[str, ...] = ("grid", "random-geometric")
#: Facility placements of :func:`place_stations`.
STATION_PLACEMENTS: tuple[str, ...] = ("spread", "random")
#: The paper's 25 kW PV stations per EV: 12 + 19 + 6 + 2 = 39 for 100 EVs.
PAPER_STATIONS_PER_EV: float = 0.39


def _fail(name: str, value: Any, fix: str) -> None:
    raise InvalidInputError(f"ScaleConfig.{name} = {value!r} is invalid: {fix}")


def _is_int(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | np.integer)


@dataclass(frozen=True)
class ScaleConfig:
    """Size and layout of a generated city-scale scenario.

    Parameters
    ----------
    n_evs : int
        Fleet size ``M`` (>= 1).
    requests_per_day : int
        Ride requests ``R`` per 06:00-24:00 day (>= 0).
    network : {"grid", "random-geometric"}
        Network generator.
    grid_rows, grid_cols : int
        Grid size (``network="grid"``); the reference is 10 x 10.
    n_areas : int
        Number of areas (``network="random-geometric"``), >= 2.
    radius : float or None
        Connection radius on the unit square (``network="random-geometric"``);
        ``None``: ``1.5 sqrt(ln n / (pi n))``, 1.5 times the connectivity
        threshold.
    station_fraction : float or None
        Share of the areas with a PV charging facility, in (0, 1]
        (default 0.1); at least one facility. ``None``: as many facilities
        as the greedy cover needs to bring *every* area within the station
        radius (:func:`place_stations` with ``n_facilities=None``; the
        city reference, :func:`ridecharge.city.city_config`).
    station_placement : {"spread", "random"}
        See :func:`place_stations`.
    stations_per_ev : float
        25 kW PV stations per EV, >= 0 (paper: 0.39); the total, at least one
        per facility, is split evenly over the facilities.
    mean_trip_hops : float or None
        Mean trip length of the demand [hops], > 0. ``None``: the synthetic
        day's gravity model with its default hop decay
        (:data:`ridecharge.demand.SYNTHETIC_HOP_DECAY`), whose trips get
        longer as the grid grows (3.6 hops on a 10 x 10 grid). Otherwise the
        decay is calibrated (:func:`calibrate_hop_decay`) so that the
        gravity model's mean trip has this length.
    grid_charge_when_low : bool or None
        Passed to the scenario's ``charging.grid_charge_when_low`` (case 1 /
        case 2: idle EVs below the low threshold charge from the grid in
        place, as in BAU); ``None`` keeps the case's default.
    case : str
        Simulation case (``"bau"``, ``"fossil"``, ``"case1"``, ``"case2"``).
    weather : str
        PV preset (``"sunny"``, ``"cloudy_am"``, ``"cloudy_pm"``).
    seed : int
        Seed of everything random: the run (initial SOC, bids, gates,
        bounds), the demand, a random network and a random placement.

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If a field is invalid (the message names it).
    """

    n_evs: int = 1000
    requests_per_day: int = 25_000
    network: str = "grid"
    grid_rows: int = 10
    grid_cols: int = 10
    n_areas: int = 100
    radius: float | None = None
    station_fraction: float | None = 0.1
    station_placement: str = "spread"
    stations_per_ev: float = PAPER_STATIONS_PER_EV
    mean_trip_hops: float | None = None
    grid_charge_when_low: bool | None = None
    case: str = "case1"
    weather: str = "sunny"
    seed: int = 0

    def __post_init__(self) -> None:
        if not _is_int(self.n_evs) or self.n_evs < 1:
            _fail("n_evs", self.n_evs, "need an integer >= 1 (e.g. 1000).")
        if not _is_int(self.requests_per_day) or self.requests_per_day < 0:
            _fail("requests_per_day", self.requests_per_day, "need an integer >= 0.")
        if self.network not in NETWORK_KINDS:
            _fail("network", self.network, f"choose one of {', '.join(NETWORK_KINDS)}.")
        for name in ("grid_rows", "grid_cols"):
            value = getattr(self, name)
            if not _is_int(value) or value < 1:
                _fail(name, value, "need an integer >= 1.")
        if not _is_int(self.n_areas) or self.n_areas < 2:
            _fail("n_areas", self.n_areas, "need an integer >= 2.")
        if self.radius is not None and not (math.isfinite(self.radius) and self.radius > 0):
            _fail("radius", self.radius, "need a positive length on the unit square, or None.")
        if self.station_fraction is not None and not (0 < self.station_fraction <= 1):
            _fail("station_fraction", self.station_fraction,
                  "need a share in (0, 1] (e.g. 0.1), or None (cover every area).")
        if self.station_placement not in STATION_PLACEMENTS:
            _fail("station_placement", self.station_placement,
                  f"choose one of {', '.join(STATION_PLACEMENTS)}.")
        if self.station_fraction is None and self.station_placement != "spread":
            _fail("station_placement", self.station_placement,
                  "station_fraction=None (cover every area) needs placement 'spread'.")
        if self.mean_trip_hops is not None and not (
                math.isfinite(self.mean_trip_hops) and self.mean_trip_hops > 0):
            _fail("mean_trip_hops", self.mean_trip_hops,
                  "need a finite length > 0 [hops] (paper: about 1.4), or None.")
        if self.grid_charge_when_low is not None and not isinstance(
                self.grid_charge_when_low, bool):
            _fail("grid_charge_when_low", self.grid_charge_when_low, "need True, False or None.")
        if not (math.isfinite(self.stations_per_ev) and self.stations_per_ev >= 0):
            _fail("stations_per_ev", self.stations_per_ev, "need a finite value >= 0 (paper 0.39).")
        if not _is_int(self.seed) or self.seed < 0:
            _fail("seed", self.seed, "need an integer >= 0.")

    @property
    def area_count(self) -> int:
        """Number of areas of the generated network."""
        if self.network == "grid":
            return int(self.grid_rows * self.grid_cols)
        return int(self.n_areas)

    @property
    def n_facilities(self) -> int | None:
        """Number of PV charging facilities; ``None``: as many as covering every area needs."""
        if self.station_fraction is None:
            return None
        return max(1, round(self.station_fraction * self.area_count))


def place_stations(network: Network, n_facilities: int | None, radius_hops: int, *,
                   placement: str = "spread",
                   rng: np.random.Generator | None = None) -> tuple[int, ...]:
    """Choose the areas of the PV charging facilities.

    Parameters
    ----------
    network : Network
    n_facilities : int or None
        Number of facilities, ``1 <= n_facilities <= network.n_areas``;
        ``None`` (``"spread"`` only): keep adding facilities until every area
        lies within ``radius_hops`` of one (a greedy dominating set; on a
        connected network it always ends, at worst with every area).
    radius_hops : int
        Station radius of the charge requests [hops] (paper: 1).
    placement : {"spread", "random"}
        ``"spread"``: greedy maximum coverage -- each facility goes to the
        area that brings the most areas not yet within ``radius_hops`` of a
        facility (ties: lowest index), deterministic. ``"random"``: a
        uniform draw without replacement from ``rng``.
    rng : numpy.random.Generator, optional
        Needed for ``"random"``.

    Returns
    -------
    tuple of int
        Sorted area indices.

    Raises
    ------
    InvalidInputError
        On a bad count, an unknown placement or a missing ``rng``.
    """
    n = network.n_areas
    if n_facilities is None:
        if placement != "spread":
            raise InvalidInputError(
                f"n_facilities=None (cover every area) needs placement='spread', got "
                f"{placement!r}.")
    elif not _is_int(n_facilities) or not 1 <= n_facilities <= n:
        raise InvalidInputError(
            f"n_facilities must be an integer in 1..{n} (the number of areas) or None, got "
            f"{n_facilities!r}.")
    if placement == "random":
        if rng is None:
            raise InvalidInputError("placement='random' needs rng (a numpy Generator).")
        return tuple(sorted(int(a) for a in rng.choice(n, size=n_facilities, replace=False)))
    if placement != "spread":
        raise InvalidInputError(
            f"placement = {placement!r} is unknown; choose one of {', '.join(STATION_PLACEMENTS)}.")
    reach = np.asarray(network.hops) <= radius_hops
    covered = np.zeros(n, dtype=bool)
    chosen = np.zeros(n, dtype=bool)
    while not (covered.all() if n_facilities is None else chosen.sum() == n_facilities):
        gain = (reach & ~covered[None, :]).sum(axis=1)
        gain[chosen] = -1
        best = int(np.argmax(gain))
        chosen[best] = True
        covered |= reach[best]
    return tuple(int(a) for a in np.flatnonzero(chosen))


def mean_trip_hops(network: Network, hop_decay: float) -> float:
    """Mean trip length of the synthetic gravity OD model on ``network`` [hops].

    ``sum_od G[o, d] hops[o, d]`` with ``G`` =
    :func:`ridecharge.demand.synthetic_od_matrix` (equal area weights on a
    network other than the paper's).

    Raises
    ------
    InvalidInputError
        If ``hop_decay`` is negative or not finite.
    """
    od = synthetic_od_matrix(network, hop_decay=hop_decay)
    return float((od * np.asarray(network.hops)).sum())


def calibrate_hop_decay(network: Network, target_hops: float, *, tol: float = 1e-6) -> float:
    """The gravity hop decay whose mean trip on ``network`` is ``target_hops`` long.

    The mean trip length (:func:`mean_trip_hops`) falls monotonically from
    the mean hop distance (decay 0) towards 0 (intra-area trips only) as the
    decay grows, so a bisection on the decay finds it.

    Parameters
    ----------
    network : Network
    target_hops : float
        Wanted mean trip length [hops], strictly between 0 and the mean
        distance of a uniform OD pair.
    tol : float
        Accuracy of the mean trip length [hops].

    Returns
    -------
    float
        Hop decay [1/hop], >= 0.

    Raises
    ------
    InvalidInputError
        If ``target_hops`` is not reachable on this network.
    """
    longest = mean_trip_hops(network, 0.0)
    if not (math.isfinite(target_hops) and 0 < target_hops <= longest):
        raise InvalidInputError(
            f"target_hops = {target_hops!r} is not reachable on this network: a mean trip of "
            f"(0, {longest:.3f}] hops is (the upper end with no decay).")
    lo, hi = 0.0, 1.0
    while mean_trip_hops(network, hi) > target_hops:
        lo, hi = hi, 2.0 * hi
    while True:
        mid = 0.5 * (lo + hi)
        value = mean_trip_hops(network, mid)
        if abs(value - target_hops) <= tol or hi - lo < 1e-12:
            return mid
        lo, hi = (mid, hi) if value > target_hops else (lo, mid)


def _split_evenly(total: int, parts: int) -> tuple[int, ...]:
    counts = np.full(parts, total // parts, dtype=np.int64)
    counts[: total % parts] += 1
    return tuple(int(c) for c in counts)


@dataclass(frozen=True, eq=False)
class ScaleScenario:
    """A generated scenario with everything :func:`~ridecharge.simulation.simulate` needs.

    Attributes
    ----------
    config : ScaleConfig
    scenario : Scenario
        Custom network (``network_edges``), stations and fleet; the paper's
        rules and schedules otherwise.
    network : Network
        The network the scenario's edges describe.
    demand : Demand
        ``config.requests_per_day`` requests per 06:00-24:00 day.
    pv : ndarray, shape (1440,)
        Normalized PV profile of the weather preset.
    """

    config: ScaleConfig
    scenario: Scenario
    network: Network
    demand: Demand
    pv: np.ndarray

    def simulation(self, *, reduce_slots: str = "auto") -> Any:
        """A fresh :class:`~ridecharge.simulation.Simulation` of this scenario.

        ``reduce_slots`` is passed on (exact reduction of large slots).
        """
        from ridecharge.simulation import Simulation

        return Simulation(self.scenario, demand=self.demand, pv=self.pv, network=self.network,
                          reduce_slots=reduce_slots)

    def run(self, *, merit: bool = True, reduce_slots: str = "auto",
            progress: bool = False) -> ScaleRun:
        """Simulate the scenario, timing the slots and certifying every one.

        Every solved slot carries the simulation's Nikaido–Isoda certificate
        (``certificate="ni"``) and, with ``merit=True``, the Fukushima merit
        (:func:`ridecharge.slot.slot_merit`) of the dispatched point -- on
        every slot, never a sample. The merit is timed apart
        (:attr:`ScaleRun.merit_seconds`) so that the simulation and the
        certificate costs can be told apart.

        Parameters
        ----------
        merit : bool, default True
            Compute the merit of every solved slot.
        reduce_slots : {"auto", "always", "never"}, default "auto"
            Exact reduction of large slots (see
            :class:`~ridecharge.simulation.Simulation`).
        progress : bool
            Show a progress bar.

        Returns
        -------
        ScaleRun

        Raises
        ------
        gnep.exceptions.InvalidInputError
            If ``merit`` is not a bool.
        gnep.exceptions.SolverError
            If a merit projection QP fails (no slot is left uncertified
            silently).
        """
        if not isinstance(merit, bool):
            raise InvalidInputError(f"merit must be True or False, got {merit!r}.")
        sim = self.simulation(reduce_slots=reduce_slots)
        probe = _SlotProbe(sim, merit)
        sim._solve_slot = probe
        start, cpu = time.perf_counter(), time.process_time()
        result = sim.run(progress=progress)
        elapsed = time.perf_counter() - start - probe.merit_seconds
        cpu = time.process_time() - cpu - probe.merit_cpu_seconds
        merits = pd.DataFrame(probe.merits, columns=list(_MERIT_COLUMNS))
        return ScaleRun(
            result=result,
            seconds=elapsed,
            cpu_seconds=cpu,
            slot_seconds=np.asarray(probe.slot_seconds),
            merit_seconds=probe.merit_seconds,
            merit_cpu_seconds=probe.merit_cpu_seconds,
            merits=merits,
            iterations=iteration_summary(result.slots),
            final_soc=sim.fleet.soc.copy(),
            final_area=sim.fleet.node.copy(),
        )


_MERIT_COLUMNS = ("minute", "slot", "merit", "merit_tol", "merit_zero", "merit_bounded",
                  "ni_gap", "n_evs", "n_requests", "n_pairs", "seconds")


class _SlotProbe:
    """Stands in for :mod:`ridecharge.slot` inside one simulation.

    The simulation builds its slot games through ``SlotInstance`` and
    ``solve_slot`` of the object it holds as its slot module; this one
    forwards both unchanged, times them, and computes the merit of every
    solved slot (timed apart).
    """

    def __init__(self, sim: Any, merit: bool) -> None:
        from ridecharge import slot

        self._slot = slot
        self._sim = sim
        self._merit = merit
        self._built = 0.0
        self.slot_seconds: list[float] = []
        self.merit_seconds = 0.0
        self.merit_cpu_seconds = 0.0
        self.merits: list[tuple[Any, ...]] = []

    def SlotInstance(self, *args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        instance = self._slot.SlotInstance(*args, **kwargs)
        self._built = time.perf_counter() - start
        return instance

    def solve_slot(self, instance: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        result = self._slot.solve_slot(instance, **kwargs)
        index = len(self.slot_seconds)
        self.slot_seconds.append(self._built + time.perf_counter() - start)
        if self._merit:
            start, cpu = time.perf_counter(), time.process_time()
            p = instance.n_rides
            request_ev = np.concatenate([result.ride_ev, result.charge_ev])
            pairs = int(instance.ride_pairs[0].size + instance.charge_pairs[0].size)
            certificate = self._slot.slot_merit(
                instance, request_ev, result.y[:, :p], result.y[:, p:],
                incentives=kwargs.get("incentives", True),
                ev_player=kwargs.get("ev_player", True),
            )
            seconds = time.perf_counter() - start
            self.merit_seconds += seconds
            self.merit_cpu_seconds += time.process_time() - cpu
            self.merits.append((self._sim.minute, index, certificate.value, certificate.tol,
                                certificate.zero, bool(certificate.bounded), result.ni_gap,
                                instance.n_evs, request_ev.size, pairs, seconds))
        return result


@dataclass(frozen=True, eq=False)
class ScaleRun:
    """Outcome of :meth:`ScaleScenario.run`.

    Attributes
    ----------
    result : SimulationResult
        The ordinary simulation result (series, slots, rides, metrics).
    seconds : float
        Wall time of the simulated window, merit excluded [s].
    cpu_seconds : float
        CPU time of this process over the same run, merit excluded [s]
        (steadier than the wall time on a shared machine).
    slot_seconds : ndarray
        Wall time of each solved slot (instance built + solved, NI
        certificate included) [s], in solving order.
    merit_seconds : float
        Wall time of the merits of all slots [s].
    merit_cpu_seconds : float
        CPU time of the merits [s].
    merits : DataFrame
        One row per solved slot (empty with ``merit=False``): ``minute``,
        ``slot`` (solving index), ``merit``, ``merit_tol`` (the sum of the
        per-block tolerances), ``merit_zero`` (every block's merit within its
        own tolerance: the certificate), ``merit_bounded`` (a block's value
        is the assignment-dual upper bound, :attr:`ridecharge.slot.SlotMerit.bounded`),
        ``ni_gap``, ``n_evs``,
        ``n_requests``, ``n_pairs`` (feasible pairs), ``seconds`` (wall time
        of this slot's merit [s]).
    iterations : dict
        :func:`iteration_summary` of the slots.
    final_soc : ndarray, shape (M,)
        SOC of each EV at the end of the window [kWh].
    final_area : ndarray of int, shape (M,)
        Last area reached by each EV at the end of the window.
    """

    result: Any
    seconds: float
    cpu_seconds: float
    slot_seconds: np.ndarray
    merit_seconds: float
    merit_cpu_seconds: float
    merits: pd.DataFrame
    iterations: dict[str, Any]
    final_soc: np.ndarray
    final_area: np.ndarray

    def stranded(self, network: Network) -> int:
        """EVs ending below the low threshold out of every station's radius.

        In case 1 such an EV can neither ride nor be sent a charge request,
        so it stays idle until the window ends.
        """
        sc = self.result.scenario
        hops = np.asarray(network.hops)[:, list(sc.stations.areas)].min(axis=1)
        out = hops[self.final_area] > sc.fleet.station_radius_hops
        return int(np.count_nonzero(out & (self.final_soc < sc.fleet.low_soc_kwh)))


def iteration_summary(slots: pd.DataFrame) -> dict[str, Any]:
    """Summary of the per-slot iterations (instead of per-iteration vectors).

    Parameters
    ----------
    slots : DataFrame
        ``SimulationResult.slots``.

    Returns
    -------
    dict
        ``n_slots``; ``nit_mean``, ``nit_max`` and ``nit_counts`` (sweeps ->
        number of slots); ``status_counts``; ``certified_share``;
        ``ni_gap_max``; ``n_evs_mean/max``, ``n_rides_mean/max``,
        ``n_charges_mean/max`` (slot sizes). JSON-able.
    """
    n = len(slots)
    out: dict[str, Any] = {"n_slots": n}
    if not n:
        return out
    nit = slots["nit"].to_numpy()
    values, counts = np.unique(nit, return_counts=True)
    gaps = slots["ni_gap"].to_numpy(dtype=float)
    out.update(
        nit_mean=float(nit.mean()),
        nit_max=int(nit.max()),
        nit_counts={int(v): int(c) for v, c in zip(values, counts, strict=True)},
        status_counts={str(k): int(v) for k, v in slots["status"].value_counts().items()},
        certified_share=float(slots["certified"].mean()),
        ni_gap_max=float(np.nanmax(gaps)) if np.isfinite(gaps).any() else math.nan,
    )
    for column in ("n_evs", "n_rides", "n_charges"):
        col = slots[column].to_numpy()
        out[f"{column}_mean"] = float(col.mean())
        out[f"{column}_max"] = int(col.max())
    return out


def fleet_invariant_violations(result: Any) -> list[str]:
    """Fleet invariants a run must satisfy; an empty list means all hold.

    Checks, minute by minute: the idle, riding and charging counts sum to the
    fleet; the SOC bands sum to the fleet; the mean SOC lies in
    ``[0, capacity]``; served plus missed rides equal the requests over the
    run; no EV serves two rides in one minute.

    Parameters
    ----------
    result : SimulationResult

    Returns
    -------
    list of str
        One message per violated invariant.
    """
    sc = result.scenario
    n = sc.fleet.n_evs
    s = result.series
    problems = []
    counts = s["n_idle"] + s["n_riding"] + s["n_charging"]
    if not (counts == n).all():
        problems.append(f"status counts do not sum to the fleet ({n}) in every minute")
    bands = s["soc_low"] + s["soc_mid"] + s["soc_high"]
    if not (bands == n).all():
        problems.append(f"SOC bands do not sum to the fleet ({n}) in every minute")
    soc = s["mean_soc_kwh"].to_numpy(dtype=float)
    if not ((soc >= -1e-9) & (soc <= sc.fleet.battery_kwh + 1e-9)).all():
        problems.append("mean SOC outside [0, capacity]")
    if int(s["rides_served"].sum() + s["rides_missed"].sum()) != int(s["ride_requests"].sum()):
        problems.append("served + missed rides differ from the requests")
    rides = result.rides
    served = rides[rides["served"]]
    if served.duplicated(["ev", "assigned_minute"]).any():
        problems.append("an EV was assigned two rides in one minute")
    return problems


def scale_scenario(config: ScaleConfig | None = None, **overrides: Any) -> ScaleScenario:
    """Generate a city-scale scenario (network, stations, demand, fleet).

    Parameters
    ----------
    config : ScaleConfig, optional
        Sizes and layout; default :class:`ScaleConfig` () -- the reference
        10 x 10 grid with stations in 10 % of the areas, 1 000 EVs and
        25 000 requests per day.
    **overrides
        Further :class:`~ridecharge.scenario.Scenario` options
        (``start_minute=``, ``certificate=``, ``slot_maxiter=`` ...; see
        :func:`~ridecharge.scenario.paper_scenario`). The network, the
        stations, the fleet size, case, weather and seed come from
        ``config``.

    Returns
    -------
    ScaleScenario

    Raises
    ------
    gnep.exceptions.InvalidInputError
        On an invalid configuration or override, or when no connected
        random geometric graph is found (increase ``radius``).
    """
    cfg = ScaleConfig() if config is None else config
    net_seq, station_seq, demand_seq, od_seq = np.random.SeedSequence(cfg.seed).spawn(4)
    if cfg.network == "grid":
        network = grid_network(cfg.grid_rows, cfg.grid_cols)
    else:
        n = cfg.n_areas
        radius = cfg.radius if cfg.radius is not None else 1.5 * math.sqrt(math.log(n) / (math.pi * n))
        network = random_geometric_network(n, radius, np.random.default_rng(net_seq))
    base = paper_scenario(cfg.case, cfg.weather)
    areas = place_stations(network, cfg.n_facilities, base.fleet.station_radius_hops,
                           placement=cfg.station_placement,
                           rng=np.random.default_rng(station_seq))
    total = max(len(areas), round(cfg.stations_per_ev * cfg.n_evs))
    stations = StationParams(areas=areas, n_stations=_split_evenly(total, len(areas)),
                             station_peak_kw=base.stations.station_peak_kw,
                             request_unit_kw=base.stations.request_unit_kw)
    reserved = {"network_edges", "stations", "n_evs", "fleet__n_evs", "case", "weather", "seed",
                "edge_minutes", "grid_charge_when_low", "charging__grid_charge_when_low"}
    clash = sorted(reserved & set(overrides))
    if clash:
        raise InvalidInputError(
            f"scale_scenario: {clash} come from the ScaleConfig; set them there.")
    if cfg.grid_charge_when_low is not None:
        overrides["charging__grid_charge_when_low"] = cfg.grid_charge_when_low
    scenario = base.replace(
        network_edges=network.edges, edge_minutes=round(network.edge_minutes),
        stations=stations, fleet__n_evs=cfg.n_evs, seed=cfg.seed, **overrides)
    start, end = scenario.demand_window
    # synthetic_day's window is one day plus whole days: count the midnights crossed
    days = 1 + (end - 1) // 1440 - start // 1440
    demand = synthetic_day(np.random.default_rng(demand_seq), days=days, start_minute=start,
                           end_minute=end - 1440 * (days - 1), n_per_day=cfg.requests_per_day,
                           network=network)
    if cfg.mean_trip_hops is not None:
        # synthetic_day has no commute part off the paper's network, only gravity with
        # the default decay: redraw every pair from the calibrated gravity model
        od = synthetic_od_matrix(network, hop_decay=calibrate_hop_decay(network,
                                                                        cfg.mean_trip_hops))
        cumulative = np.cumsum(od.ravel())
        pair = np.searchsorted(cumulative / cumulative[-1],
                               np.random.default_rng(od_seq).random(len(demand)), side="right")
        n = network.n_areas
        demand = Demand(demand.minute, pair // n, pair % n,
                        source=f"{demand.source}, pairs redrawn with mean trip "
                               f"{cfg.mean_trip_hops:.4g} hops")
    from ridecharge.pv import paper_profile

    return ScaleScenario(cfg, scenario, network, demand, paper_profile(cfg.weather))
