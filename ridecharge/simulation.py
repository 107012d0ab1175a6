"""Minute-by-minute fleet simulation of the paper's case study.

(ARCHITECTURE.md names this module ``simulate.py``; it is ``simulation.py``
so that the module and the function :func:`ridecharge.simulate` never shadow
each other: with both called ``simulate``, importing the submodule replaced
the package attribute and ``ridecharge.simulate(...)`` stopped working.)

:func:`simulate` runs a :class:`Simulation` over the scenario's window and
returns a :class:`SimulationResult` (per-minute series, per-slot equilibrium
summary, one row per ride request, :class:`~ridecharge.metrics.Metrics`).
Each minute (:meth:`Simulation.step`) is the composition of public phases
that an external coordinator (several fleets sharing the stations, one slot
game per minute for all of them) may call itself (class Notes):
:meth:`~Simulation.begin_minute` (advance the fleet, grid charging, collect
the rides), :meth:`~Simulation.station_counts` and
:meth:`~Simulation.charge_requests` (the PUC's requests from the PV surplus),
:meth:`~Simulation.build_slot` and :meth:`~Simulation.solve_slot` (the
:class:`ridecharge.slot.SlotInstance` and :func:`ridecharge.slot.solve_slot`,
never a solver directly), :meth:`~Simulation.finish_slot` (record, dispatch
with the compliance option) and :meth:`~Simulation.end_minute` (record the
minute, advance the clock).

Model decisions (fixed by the integrator; SPEC "The case study"):

- Randomness: one :class:`numpy.random.SeedSequence` ``(seed)`` spawned
  into independent streams, in order: demand, bids, willingness, initial
  SOC, Bernoulli gates, ``b_min``/``b_max`` bounds, compliance. Bids,
  willingness, gates and bounds are drawn up front for the whole window, so
  two cases run with the same seed see the same random numbers (common
  random numbers) and the same seed gives bit-identical outputs. An eighth
  stream orders the candidate EVs with ``tie_break="random"``. The window's
  requests are put in (minute, origin, destination) order before the draws,
  so the row order within a minute of an input never matters.
- Time: absolute minutes, 0 = 00:00 of day 0. At the first minute EV ``i``
  is idle in area ``i % n_areas``.
- Ride feasibility for an idle EV: within ``pickup_radius_hops`` of the
  pickup, SOC >= low threshold and SOC >= the energy for pickup + trip + the
  fixed minutes. Costs ``c_ij`` = hops EV -> pickup; ``w_ij = h_j - alpha
  a_ij + beta b_i`` with ``a_ij`` = hops to pickup + hops of the trip and
  ``b_i`` the occupied seats (0 for idle EVs).
- Ride-sharing (case 2): a riding EV whose riders are all willing, with a
  free seat and not yet at its destination, may take a willing rider under
  :func:`ridecharge.fleet.sharing_pickup` (same destination, pickup on the
  remaining route, detour ``2e <= 4`` min when going back to the area being
  left); the pickup radius applies to the hops along the route, and the SOC
  must cover the remaining ride plus that pair's own detour (exact for every
  rule; a negative SOC would raise :class:`ridecharge.fleet.EnergyError`).
  EVs still driving to their first pickup, or already spending the fixed
  minutes at the destination, do not share, except under
  ``Scenario.sharing_rule="authors"`` (the authors' code, issue 12);
  ``"first_half"`` is issue 7's reading of it. One assignment per EV per
  minute; ``b_i`` in ``w_ij`` is the EV's occupied seats.
- Charge requests at station ``s``: ``P_ref,s(t) = peak_s pv(t)``;
  ``surplus = P_ref,s - p_ch n_s`` with ``n_s`` the EVs charging at or heading
  to ``s`` except those within ``finishing_window_minutes`` of full; if
  ``surplus >= request_unit_kw`` (and, with the gate on, the minute's single
  Bernoulli(pv(t)) draw passes) ``floor(surplus / unit)`` requests are issued
  at ``s``. Feasible for an idle EV within ``station_radius_hops`` with
  SOC <= 2/3 capacity and enough SOC for the edges and the fixed minutes
  at the station (every charge trip takes them; ``d_ij`` = hops).
  ``round_surplus`` rounds the surplus to whole kW first (authors' code).
  ``L_s = c_RER (P_ref,s - v_ch,s p_ch)`` with ``v_ch,s`` the EVs charging at
  ``s``. Unassigned charge requests lapse (new ones are issued each minute).
- BAU: rides only, cost-only assignment (``solve_slot(incentives=False)``),
  idle EVs below the low threshold charge from the grid in place to full.
  Fossil: the same without energy (no SOC limits, no consumption, no
  charging). Case 1: ride + charge requests with Algorithm 1; low EVs do not
  grid-charge unless ``charging.grid_charge_when_low``. Case 2: case 1 +
  sharing.
- Options (off in the paper preset): ``interrupt_charging`` makes charging
  EVs (PV or grid) ride candidates, not charge candidates; an assigned one
  stops charging. ``autonomous_fleet`` calls ``solve_slot(ev_player=False)``.
  ``charging.night_grid_charging``: idle EVs below the high threshold between
  ``night_start_minute`` and ``night_end_minute`` (minute of day, 00:00-04:00)
  charge from the grid where they are, to full, unavailable meanwhile.
  ``fast_charging`` changes the charge rate and the charger power of the
  surplus rule and of ``L_s``.
- Slot solver options go to :func:`ridecharge.slot.solve_slot` unchanged:
  ``slot_method``, ``slot_maxiter``, ``slot_tol``, ``slot_proximal``,
  ``slot_damping``, ``certificate`` and the authors' code's choices
  ``puc_loss``, ``fixed_passes``, ``slot_start`` (uniform weight
  ``1 / fleet.n_evs``) and ``rsp_variant``
  (:data:`ridecharge.scenario.AUTHORS_CODE`).
- A ride not assigned in the minute it arrives is missed. With compliance
  below 1 an assigned EV declines with probability ``1 - compliance``; the
  ride is missed, or with ``redispatch_declined`` offered again in the next
  minute (and missed if not assigned then). A declined charge request lapses.
- Slots: a minute with no request, or with no candidate EV having a feasible
  pair, is not solved and has no row in ``slots`` (its rides are missed).
  Candidate EVs (rows of the slot game) are the available EVs with at least
  one feasible pair; the others cannot be assigned anyway.
- PV: a profile of 1440 values repeats every day; a longer one is indexed by
  absolute minute. Power drawn at minute ``t`` is the charging of the
  advance of minute ``t``, compared with ``P_ref,s(t)``.

Performance: the per-minute work is vectorized over the EV arrays (no Python
loop over EVs); the recorder fills preallocated arrays and builds each
DataFrame once at the end (see ``benchmarks/bench_day.py``). The slot's
candidate EVs (those with a feasible pair) are found from per-area minima
before any (EV, request) array is built, and slots of 100 000 entries or
more are reduced exactly (``reduce_slots``; ``benchmarks/bench_scale.py``).

Modules: the slot's feasibility rules and arrays are in
:mod:`ridecharge.slot_builder`, the inputs' checks in
:mod:`ridecharge.simulation_inputs`, the records passed between the phases
in :mod:`ridecharge.simulation_phases`, the result in
:mod:`ridecharge.simulation_result` (public names re-exported here).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.fleet import IDLE, AdvanceReport, Fleet
from ridecharge.metrics import Recorder, SlotRecorder, compute_metrics
from ridecharge.network import Network
from ridecharge.scenario import Scenario
from ridecharge.simulation_inputs import build_network, pv_per_minute, window_rides
from ridecharge.simulation_phases import (
    MinuteState,
    RideOutcomes,
    SlotDraft,
    check_slot_result,
    dispatch_slot,
)
from ridecharge.simulation_result import RIDE_COLUMNS, SimulationResult
from ridecharge.slot_builder import (
    SlotTables,
    candidate_pool,
    slot_arrays,
    slot_tables,
    usable_candidates,
)

__all__ = [
    "REDUCE_MIN_ENTRIES",
    "RIDE_COLUMNS",
    "MinuteState",
    "Simulation",
    "SimulationResult",
    "SlotDraft",
    "SlotTables",
    "simulate",
]

_EPS = 1e-9
_N_STREAMS = 8
#: ``reduce_slots="auto"`` reduces a slot from this many (EV, request) entries on.
REDUCE_MIN_ENTRIES = 100_000
#: Valid ``reduce_slots`` values of :class:`Simulation`.
REDUCE_MODES: tuple[str, ...] = ("auto", "always", "never")
_NO_RIDES = np.zeros(0, dtype=np.int64)


class Simulation:
    """A seeded, steppable simulation of one scenario.

    Parameters
    ----------
    scenario : Scenario
        All parameters.
    demand : Demand, optional
        Ride requests (:class:`ridecharge.demand.Demand`: sorted absolute
        ``minute``, ``origin``, ``destination`` area indices). Default: the
        embedded synthetic day(s) covering the window. Requests outside the
        window are ignored.
    pv : ndarray, optional
        Normalized PV profile in [0, 1] (1440 values repeated daily, or one
        per absolute minute). Default: :func:`ridecharge.pv.paper_profile`
        of ``scenario.weather``.
    network : Network, optional
        Overrides the scenario's network.
    on_slot : callable, optional
        ``on_slot(minute, instance, result)`` is called after each solved
        slot with the absolute minute [min], the
        :class:`~ridecharge.slot.SlotInstance` and its
        :class:`~ridecharge.slot.SlotResult`, before the dispatch (to collect
        instances for analysis; its return value is ignored). Instances are
        immutable and may be kept.
    reduce_slots : {"auto", "always", "never"}, default "auto"
        Exact reduction of large slots (:func:`ridecharge.slot_builder.reduce_slot`:
        copies of an idle EV beyond the requests they could serve, and charge
        requests beyond the EVs that could take them, leave the slot game).
        ``"auto"`` applies it from :data:`REDUCE_MIN_ENTRIES` (EV, request)
        entries on, so the paper's slots (100 EVs, at most ~1 600 entries in
        a day) are never reduced and their outputs are unchanged; at city
        scale it makes the slot arrays small. Same served counts, values and
        certificates; on ties another EV of the same class may be
        dispatched. The ``slots`` table then records the reduced game's size
        (``n_evs``, ``n_charges``); the series keeps the issued charge
        requests.

    Attributes
    ----------
    fleet : Fleet
        EV state arrays (inspect them between :meth:`step` calls).
    tables : SlotTables
        The feasibility lookup tables of the slot game
        (:func:`ridecharge.slot_builder.slot_tables`).
    last_advance : AdvanceReport or None
        What the fleet's advance did in the last simulated minute.
    ride_minute, ride_origin, ride_dest, ride_bid, ride_willing : ndarray
        The window's ride requests, bids [USD] and willingness draws.
    served, ride_ev, assignments, declines : ndarray
        Ride outcomes so far (``assignments`` counts accepted assignments
        and is at most 1); the arrays of ``outcomes``
        (:class:`~ridecharge.simulation_phases.RideOutcomes`).
    ride_bounds, charge_bounds : tuple of float
        Bounds of the ride and charge incentives of the slot game [-].
    station_area : ndarray of int, shape (S,)
        Area of each station.
    recorder, slot_recorder : Recorder, SlotRecorder
        Per-minute and per-slot records.

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If the demand or PV profile do not fit the scenario.

    Notes
    -----
    Set-up builds lookup tables of size ``n_areas**3`` (minimum SOC per EV
    area, origin and destination; path membership for ride-sharing), fine
    for city-scale graphs of up to a few hundred areas.

    **Phases of a minute.** :meth:`step` is the composition of
    :meth:`begin_minute`, :meth:`station_counts`, :meth:`charge_requests`,
    :meth:`build_slot`, :meth:`solve_slot`, :meth:`finish_slot` and
    :meth:`end_minute` (its source is the reference),
    and these phases are public so that a coordinator can run several
    simulations in lockstep (K operators sharing the stations' chargers)
    and solve one joint game per minute. The phases must come in this
    order, once per minute; :meth:`station_counts`,
    :meth:`charge_requests`, :meth:`pv_reference`, :meth:`loss_target`
    and :meth:`charge_incentive_bounds` are queries (no state changes)
    about the minute in progress. Each simulation keeps its own random
    streams, so every fleet's draws are those of its own run. A
    coordinator that passes the *combined* station counts and solves a
    joint game itself::

        sims = [Simulation(scenario_k, demand=demand_k) for ...]
        while not sims[0].done:
            states = [s.begin_minute() for s in sims]
            counts = [s.station_counts() for s in sims]
            committed = sum(c for c, _ in counts)
            v_ch = sum(v for _, v in counts)
            req = sims[0].charge_requests(committed)   # one PUC for all fleets
            drafts = [s.build_slot(st, req, v_ch, reduce=False)
                      for s, st in zip(sims, states)]
            results = solve_jointly(drafts)   # a SlotResult per draft (None for None)
            for s, st, d, res in zip(sims, states, drafts, results):
                s.finish_slot(st, d, res)
                s.end_minute(st)

    :meth:`finish_slot` accepts any :class:`~ridecharge.slot.SlotResult`
    for ``draft.instance`` (``ride_ev``, ``charge_ev`` are instance rows or
    -1, incentives per request, status and certificates as recorded in
    ``slots``); ``draft.evs`` maps the instance's rows to EV indices and
    ``draft.req_station`` its charge columns to stations. A fleet whose
    draft is ``None`` (nothing to solve) gets ``finish_slot(state, None,
    None)``. With ``reduce=False`` every fleet's instance has the same
    charge columns (``req_station`` in the given order), as a joint game
    with shared requests needs.

    Examples
    --------
    >>> from ridecharge.scenario import paper_scenario
    >>> sim = Simulation(paper_scenario("case1", start_minute=600, end_minute=620))
    >>> while not sim.done:
    ...     sim.step()
    >>> result = sim.result()

    The same minutes through the phases:

    >>> sim = Simulation(paper_scenario("case1", start_minute=600, end_minute=602))
    >>> state = sim.begin_minute()
    >>> committed, v_ch = sim.station_counts()
    >>> draft = sim.build_slot(state, sim.charge_requests(committed), v_ch)
    >>> sim.finish_slot(state, draft, sim.solve_slot(draft) if draft else None)
    >>> sim.end_minute(state)
    >>> sim.minute
    601
    """

    def __init__(self, scenario: Scenario, *, demand: Any = None, pv: np.ndarray | None = None,
                 network: Network | None = None,
                 on_slot: Callable[[int, Any, Any], Any] | None = None,
                 reduce_slots: str = "auto") -> None:
        sc = scenario
        self.scenario = sc
        if reduce_slots not in REDUCE_MODES:
            raise ValueError(
                f"reduce_slots: unknown {reduce_slots!r}; valid: {', '.join(REDUCE_MODES)}")
        self._reduce = reduce_slots
        self.on_slot = on_slot
        self.network = network if network is not None else build_network(sc)
        net = self.network
        if any(a >= net.n_areas for a in sc.stations.areas):
            raise InvalidInputError(
                f"Scenario.stations.areas = {sc.stations.areas} refer to areas outside the "
                f"network (n_areas = {net.n_areas}).")
        self._hops = np.asarray(net.hops)
        streams = [np.random.default_rng(s)
                   for s in np.random.SeedSequence(sc.seed).spawn(_N_STREAMS)]
        (rng_demand, rng_bids, rng_willing, rng_soc, rng_gates, rng_bounds,
         self._rng_comply) = streams[:7]

        self.minutes = np.arange(sc.start_minute, sc.end_minute, dtype=np.int64)
        n_min = self.minutes.size
        if pv is None:
            from ridecharge.pv import paper_profile

            pv = paper_profile(sc.weather)
        self.pv = pv_per_minute(pv, self.minutes)

        if demand is None:
            demand = self._default_demand(rng_demand)
        self.n_requests_read = len(demand.minute)
        self.ride_minute, self.ride_origin, self.ride_dest = window_rides(demand, sc, net.n_areas)
        n_rides = self.ride_minute.size
        self._ride_offsets = np.searchsorted(
            self.ride_minute, np.arange(sc.start_minute, sc.end_minute + 1))
        self._ride_trip = self._hops[self.ride_origin, self.ride_dest]

        inc = sc.incentives
        lo = inc.values_at("h_lo", self.ride_minute)
        hi = inc.values_at("h_hi", self.ride_minute)
        self.ride_bid = lo + (hi - lo) * rng_bids.random(n_rides)
        self.ride_willing = rng_willing.random(n_rides) < sc.willingness
        self.alpha = inc.values_at("alpha", self.minutes)
        self.beta = inc.values_at("beta", self.minutes)
        self.c_rer = inc.values_at("c_rer", self.minutes)
        gate_draw = rng_gates.random(n_min)
        self.gate = gate_draw < self.pv if sc.bernoulli_gate else np.ones(n_min, dtype=bool)
        n_st = len(sc.stations.areas)
        self.b_min = rng_bounds.uniform(inc.b_min_low, inc.b_min_high, size=(n_min, n_st))
        self.b_max = rng_bounds.uniform(inc.b_max_low, inc.b_max_high, size=(n_min, n_st))
        self.station_area = np.asarray(sc.stations.areas, dtype=np.int64)
        self.p_ref = self.pv[:, None] * np.asarray(sc.stations.peak_kw)[None, :]

        fp = sc.fleet
        if fp.initial_soc == "full":
            soc = np.full(fp.n_evs, fp.battery_kwh)
        else:
            soc = rng_soc.uniform(fp.initial_soc_min_kwh, fp.battery_kwh, size=fp.n_evs)
        self.fleet = Fleet(
            net, soc, np.arange(fp.n_evs) % net.n_areas,
            capacity_kwh=fp.battery_kwh,
            drive_kwh_per_min=fp.drive_kwh_per_min if sc.uses_energy else 0.0,
            charge_kwh_per_min=sc.charging.rate_kwh_per_min,
            n_stations=n_st,
            trip_fixed_minutes=fp.trip_fixed_minutes,
            charge_fixed_minutes=fp.charge_trip_fixed_minutes,
            charge_start_delay_minutes=sc.charge_start_delay_minutes,
        )
        self.initial_soc = soc.copy()

        self.outcomes = RideOutcomes.empty(n_rides)
        out = self.outcomes
        self.served, self.ride_ev, self.assigned_minute = out.served, out.ev, out.assigned_minute
        self.ride_incentive, self.shared = out.incentive, out.shared
        self.declines, self.assignments = out.declines, out.assignments
        self._carried = _NO_RIDES
        self._ride_ids = np.arange(n_rides, dtype=np.int64)

        # Constants of the per-minute loop, looked up once.
        self._low = fp.low_soc_kwh
        self._high = fp.high_soc_kwh
        self._finishing_soc = fp.battery_kwh - (sc.charging.finishing_window_minutes
                                                * sc.charging.rate_kwh_per_min) - _EPS
        self.tables = slot_tables(sc, net, self.station_area, self.fleet)
        self._station_index = np.arange(n_st, dtype=np.int64)
        self._zero_loss = np.zeros(n_st)
        self.ride_bounds = (inc.ride_min, inc.ride_max)
        self.charge_bounds = (inc.charge_min, inc.charge_max)
        self._sharing = sc.ride_sharing
        self._grid_low = sc.uses_energy and sc.grid_charge_when_low
        self._night = sc.uses_energy and sc.charging.night_grid_charging
        self._count_last = sc.count_last_charging_minute
        self._rng_tie = streams[7] if sc.tie_break == "random" else None

        self.station_labels = tuple(net.labels[a] for a in self.station_area)
        self.recorder = Recorder(sc.start_minute, n_min, self.station_labels)
        self.slot_recorder = SlotRecorder(n_min)
        self.last_advance: AdvanceReport | None = None
        self.row = 0
        self._solve_slot: Any = None
        self._state: MinuteState | None = None

    # ----------------------------------------------------------------- set-up
    def _default_demand(self, rng: np.random.Generator) -> Any:
        from ridecharge.demand import synthetic_day

        sc = self.scenario
        seed = int(rng.integers(2**31 - 1)) if sc.demand_from_seed else sc.demand_seed
        start, end = sc.demand_window
        return synthetic_day(seed=seed, start_minute=start, end_minute=end,
                             network=self.network)

    @property
    def done(self) -> bool:
        """True once every minute of the window has been simulated."""
        return self.row >= self.minutes.size

    @property
    def minute(self) -> int:
        """Absolute minute the next :meth:`step` (or the minute in progress) simulates."""
        return int(self.scenario.start_minute + self.row)

    @property
    def solve_options(self) -> dict[str, Any]:
        """Keyword options of :func:`ridecharge.slot.solve_slot` for this scenario.

        What :meth:`solve_slot` passes (method, iterations, tolerance,
        certificate, the authors' code's choices ...), for a coordinator that
        solves a joint instance the same way.
        """
        sc = self.scenario
        return {
            "method": sc.slot_method,
            "maxiter": sc.slot_maxiter,
            "tol": sc.slot_tol,
            "incentives": sc.issues_charge_requests,
            "ev_player": not sc.autonomous_fleet,
            "certificate": sc.certificate,
            "proximal": sc.slot_proximal,
            "damping": sc.slot_damping,
            "puc_loss": sc.puc_loss,
            "fixed_passes": sc.fixed_passes,
            "start": sc.slot_start,
            "start_weight": 1.0 / sc.fleet.n_evs,
            "rsp_variant": sc.rsp_variant,
        }

    # ------------------------------------------------------------------- step
    def step(self) -> None:
        """Simulate one minute (advance, charge requests, slot game, dispatch, record).

        The composition of the phases (class Notes): :meth:`begin_minute`,
        :meth:`station_counts`, :meth:`charge_requests`, :meth:`build_slot`,
        :meth:`solve_slot`, :meth:`finish_slot`, :meth:`end_minute`.

        Raises
        ------
        RuntimeError
            If the window is already finished or a minute is in progress.
        """
        state = self.begin_minute()
        if self.scenario.issues_charge_requests:
            committed, v_ch = self.station_counts()
            req_station = self.charge_requests(committed)
        else:
            v_ch = None
            req_station = _NO_RIDES
        draft = self.build_slot(state, req_station, v_ch)
        result = self.solve_slot(draft) if draft is not None else None
        self.finish_slot(state, draft, result)
        self.end_minute(state)

    def _current(self, state: MinuteState, phase: str) -> None:
        if self._state is None or state is not self._state:
            raise RuntimeError(
                f"{phase}: the state is not the minute in progress; call begin_minute() first "
                "and pass the state it returned.")

    def begin_minute(self) -> MinuteState:
        """Phase 1: advance the fleet one minute, start grid charging, collect the rides.

        Advances the fleet (movement, energy, charging progress, arrivals,
        drop-offs), starts grid charging where it applies (BAU low SOC, the
        night option) and collects the minute's rides (those re-offered
        after a decline, then the new ones). No charge requests yet.

        Returns
        -------
        MinuteState
            The minute in progress, to pass to the later phases.

        Raises
        ------
        RuntimeError
            If the window is finished or the previous minute was not ended
            (:meth:`end_minute`).
        """
        if self.done:
            raise RuntimeError("the simulation window is finished; call result().")
        if self._state is not None:
            raise RuntimeError(
                f"minute {self._state.minute} is in progress; call end_minute(state) first.")
        sc = self.scenario
        fleet = self.fleet
        r = self.row
        t = int(self.minutes[r])
        report = fleet.advance()
        self.last_advance = report

        if self._grid_low or self._night:
            idle = fleet.status == IDLE
            start = idle & (fleet.soc < self._low) if self._grid_low else None
            ch = sc.charging
            if self._night and ch.night_start_minute <= t % 1440 < ch.night_end_minute:
                night = idle & (fleet.soc < self._high - _EPS)
                start = night if start is None else start | night
            if start is not None and np.count_nonzero(start):
                fleet.start_grid_charging(start.nonzero()[0])

        lo, hi = self._ride_offsets[r], self._ride_offsets[r + 1]
        new = self._ride_ids[lo:hi]
        rides = np.concatenate([self._carried, new]) if self._carried.size else new
        self._carried = _NO_RIDES
        self._state = MinuteState(row=r, minute=t, rides=rides, new_rides=int(new.size),
                                  advance=report)
        return self._state

    def station_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """EVs committed to each station (surplus rule) and charging there (``v_ch,s``).

        Returns
        -------
        committed : ndarray of int, shape (S,)
            EVs charging at or heading to each station, except those within
            ``finishing_window_minutes`` of full.
        charging : ndarray of int, shape (S,)
            EVs charging at each station (``v_ch,s`` of ``L_s``).
        """
        fleet = self.fleet
        n_st = self.station_area.size
        st = fleet.station
        has = st >= 0
        if not np.count_nonzero(has):
            zero = np.zeros(n_st, dtype=np.int64)
            return zero, zero
        charging = has & fleet.charging
        finishing = charging & (fleet.soc >= self._finishing_soc)
        committed = np.bincount(st[has & ~finishing], minlength=n_st)
        v_ch = np.bincount(st[charging], minlength=n_st)
        return committed, v_ch

    def _station_vector(self, name: str, value: np.ndarray) -> np.ndarray:
        value = np.asarray(value)
        if value.shape != self.station_area.shape:
            raise InvalidInputError(
                f"{name} must have one entry per station, shape {self.station_area.shape}, got "
                f"{value.shape}.")
        return value

    def charge_requests(self, committed: np.ndarray) -> np.ndarray:
        """This minute's charge requests from the committed EVs per station.

        ``surplus = P_ref,s - p_ch committed_s``; ``floor(surplus / unit)``
        requests at ``s`` when the minute's gate passes (module docstring).
        A coordinator of several fleets passes the sum of their counts.

        Parameters
        ----------
        committed : ndarray of int, shape (S,)
            EVs committed to each station (:meth:`station_counts`).

        Returns
        -------
        ndarray of int
            Station index of each request, grouped by station (increasing).

        Raises
        ------
        gnep.exceptions.InvalidInputError
            If ``committed`` does not have one entry per station.
        """
        committed = self._station_vector("committed", committed)
        r = self.row
        if not self.gate[r]:
            return _NO_RIDES
        sc = self.scenario
        surplus = self.p_ref[r] - sc.charging.power_kw * committed
        if sc.round_surplus:
            surplus = np.round(surplus)
        unit = sc.stations.request_unit_kw
        count = np.floor(np.maximum(surplus, 0.0) / unit + _EPS).astype(np.int64)
        if not np.count_nonzero(count):
            return _NO_RIDES
        return np.repeat(self._station_index, count)

    def pv_reference(self) -> np.ndarray:
        """``P_ref,s`` of the minute in progress, per station [kW] (shape (S,))."""
        return self.p_ref[self.row]

    def loss_target(self, v_ch: np.ndarray | None) -> np.ndarray:
        """The PUC's loss targets ``L_s = c_RER (P_ref,s - v_ch,s p_ch)`` of the minute.

        Parameters
        ----------
        v_ch : ndarray of int, shape (S,), or None
            EVs charging at each station (a coordinator passes the combined
            count); ``None``: zero targets (no charge requests, BAU/fossil).

        Returns
        -------
        ndarray, shape (S,)
            Loss target per station [USD/min scale of ``c_rer`` x kW].
        """
        if v_ch is None:
            return self._zero_loss
        v_ch = self._station_vector("v_ch", v_ch)
        r = self.row
        return self.c_rer[r] * (self.p_ref[r] - v_ch * self.scenario.charging.power_kw)

    def charge_incentive_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-station bounds ``(rho_min, rho_max)`` of the minute's charge incentives [-]."""
        r = self.row
        return self.b_min[r], self.b_max[r]

    def build_slot(self, state: MinuteState, req_station: np.ndarray, v_ch: np.ndarray | None,
                   *, reduce: bool | None = None) -> SlotDraft | None:
        """Phase 3: this fleet's slot game of the minute, or ``None`` if nothing to solve.

        Candidates are the available EVs with a feasible pair
        (:func:`ridecharge.slot_builder.usable_candidates`, randomly ordered
        with ``tie_break="random"``), plus with ride sharing the busy EVs
        that may take a shared rider.

        Parameters
        ----------
        state : MinuteState
            From :meth:`begin_minute`.
        req_station : ndarray of int
            Station of each charge request (:meth:`charge_requests`; empty
            without requests).
        v_ch : ndarray of int, shape (S,), or None
            EVs charging per station for the loss targets
            (:meth:`loss_target`); ``None`` for zero targets.
        reduce : bool, optional
            Override the exact reduction of large slots (``None``: the
            ``reduce_slots`` rule; a coordinator that needs every request
            column of a shared game passes ``False``).

        Returns
        -------
        SlotDraft or None
            The instance and the bookkeeping of its dispatch; ``None``
            without requests or without a candidate having a feasible pair
            (the minute's rides are then missed).

        Raises
        ------
        RuntimeError
            If ``state`` is not the minute in progress or its slot is
            already built.
        """
        self._current(state, "build_slot")
        if state.built:
            raise RuntimeError("build_slot: this minute's slot is already built.")
        state.built = True
        req_station = np.asarray(req_station, dtype=np.int64)
        state.charge_requests = int(req_station.size)
        rides = state.rides
        if not (rides.size or req_station.size):
            return None
        fleet = self.fleet
        tables = self.tables
        r = state.row
        origin = self.ride_origin[rides]
        dest = self.ride_dest[rides]
        cand = usable_candidates(tables, fleet, candidate_pool(tables, fleet), origin, dest,
                                 req_station)
        if self._rng_tie is not None and cand.size > 1:
            # equal-cost assignments go to the EV met first: a random row order
            # breaks ties at random (seeded), as a MILP solver's tie-breaking may
            cand = cand[self._rng_tie.permutation(cand.size)]
        if reduce is None:
            threshold = {"auto": REDUCE_MIN_ENTRIES, "always": 0.0, "never": math.inf}[self._reduce]
        else:
            threshold = 0.0 if reduce else math.inf
        arrays = slot_arrays(tables, fleet, cand, origin, dest,
                             self.ride_willing[rides] if self._sharing else None, req_station,
                             reduce_min_entries=threshold)
        if arrays.rows.size == 0:
            return None
        c_ride = arrays.ride_cost
        if arrays.occupied is None:
            # stationary rows only: w depends on the EV's area alone, so one row per
            # area and a gather (the same values as the (EV, ride) formula below)
            hops = self.tables.hops[:, self.ride_origin[rides]].astype(float)
            w = (self.ride_bid[rides] - self.alpha[r] * (hops + self._ride_trip[rides]))[
                fleet.node[arrays.cand[arrays.rows]]]
        else:
            w = self.ride_bid[rides] - self.alpha[r] * (c_ride + self._ride_trip[rides])
            if self.beta[r]:
                w += (self.beta[r] * arrays.occupied)[:, None]
        rho_min, rho_max = self.charge_incentive_bounds()
        instance = self._slot_module().SlotInstance(
            ride_cost=c_ride,
            charge_cost=arrays.charge_cost,
            ride_feasible=arrays.ride_feasible,
            charge_feasible=arrays.charge_feasible,
            ride_fixed_incentive=w,
            charge_station=arrays.req_station,
            loss_target=self.loss_target(v_ch),
            rho_min=rho_min,
            rho_max=rho_max,
            ride_bounds=self.ride_bounds,
            charge_bounds=self.charge_bounds,
        )
        draft = SlotDraft(minute=state.minute, row=r, rides=rides, instance=instance,
                          arrays=arrays)
        state.draft = draft
        return draft

    def solve_slot(self, draft: SlotDraft) -> Any:
        """Phase 3': solve ``draft.instance`` with the scenario's method and options.

        :func:`ridecharge.slot.solve_slot` with :attr:`solve_options`.

        Returns
        -------
        SlotResult
        """
        return self._slot_module().solve_slot(draft.instance, **self.solve_options)

    def _slot_module(self) -> Any:
        if self._solve_slot is None:
            from ridecharge import slot

            self._solve_slot = slot
        return self._solve_slot

    def _comply(self, n: int) -> np.ndarray | None:
        """Acceptance draws of ``n`` assignments (``None``: all accept)."""
        c = self.scenario.compliance_probability
        if n == 0 or c >= 1.0:
            return None
        return self._rng_comply.random(n) < c

    def finish_slot(self, state: MinuteState, draft: SlotDraft | None, result: Any) -> None:
        """Phase 4: record the solved slot, dispatch it and update the ride outcomes.

        Parameters
        ----------
        state : MinuteState
            The minute in progress.
        draft : SlotDraft or None
            From :meth:`build_slot` of this minute (``None``: nothing was
            solved and the minute's rides are missed).
        result : SlotResult or None
            A result for ``draft.instance``, from :meth:`solve_slot` or from
            a joint game of a coordinator (same field meanings: ``ride_ev``
            and ``charge_ev`` give the instance row per request or -1, the
            incentives per request, the status and certificates recorded in
            ``slots``); ``None`` with ``draft=None``.

        Raises
        ------
        RuntimeError
            If ``state`` is not the minute in progress, the slot was already
            finished, or ``draft`` is not this minute's.
        gnep.exceptions.InvalidInputError
            If ``result`` does not fit ``draft.instance``.
        """
        self._current(state, "finish_slot")
        if state.finished:
            raise RuntimeError("finish_slot: this minute's slot is already finished.")
        if draft is not state.draft:
            raise RuntimeError("finish_slot: draft is not the one build_slot returned this minute.")
        if draft is not None:
            if result is None:
                raise InvalidInputError("finish_slot: a draft needs its SlotResult (got None).")
            check_slot_result(draft, result)
            self.slot_recorder.record(state.minute, int(draft.arrays.rows.size), draft.n_rides,
                                      draft.n_charges, result)
            if self.on_slot is not None:
                self.on_slot(state.minute, draft.instance, result)
        elif result is not None:
            raise InvalidInputError("finish_slot: a result was given without its draft.")
        self._dispatch(state, draft, result)
        state.finished = True

    def _dispatch(self, state: MinuteState, draft: SlotDraft | None, result: Any) -> None:
        """Dispatch a solved slot (or none), update the ride outcomes and the declines."""
        rides = state.rides
        done = None if draft is None else dispatch_slot(
            self.fleet, draft, result, self._comply, self.outcomes, self.ride_origin,
            self.ride_dest, self.ride_willing, self.station_area, self.tables.interrupt)
        served_now = 0 if done is None else done.served
        missed_now = rides.size - served_now
        if done is not None and done.declined.size:
            declined = done.declined
            self.declines[declined] += 1
            if self.scenario.redispatch_declined:
                # offered once more: a ride declined a second time is missed
                again = declined[self.declines[declined] == 1]
                self._carried = again
                missed_now -= again.size
        state.served = int(served_now)
        state.missed = int(missed_now)
        if done is not None:
            state.charges = done.charges
            state.mean_ride_incentive = done.mean_ride_incentive
            state.mean_charge_incentive = done.mean_charge_incentive

    def end_minute(self, state: MinuteState) -> None:
        """Phase 5: record the minute's series row and advance the clock.

        A minute whose slot was never built or finished (no
        :meth:`finish_slot`) counts its rides as missed.

        Raises
        ------
        RuntimeError
            If ``state`` is not the minute in progress, or its slot was built
            but not finished.
        """
        self._current(state, "end_minute")
        if not state.finished:
            if state.draft is not None:
                raise RuntimeError("end_minute: the minute's slot was built but not finished; "
                                   "call finish_slot(state, draft, result) first.")
            self._dispatch(state, None, None)
            state.finished = True
        fleet = self.fleet
        report = state.advance
        soc = fleet.soc
        low = int(np.count_nonzero(soc < self._low))
        high = int(np.count_nonzero(soc > self._high))
        self.recorder.record(
            counts=fleet.counts(),
            soc_bands=(low, soc.size - low - high, high),
            mean_soc=float(np.add.reduce(soc)) / soc.size if soc.size else math.nan,
            ride_requests=state.new_rides,
            rides_served=state.served,
            rides_missed=state.missed,
            charge_requests=state.charge_requests,
            charges_assigned=state.charges,
            mean_ride_incentive=state.mean_ride_incentive,
            mean_charge_incentive=state.mean_charge_incentive,
            pv_kw=self.p_ref[state.row],
            draw_kw=(report.station_kw if self._count_last
                     else report.station_kw - report.station_last_kw),
            grid_charging_kw=report.grid_charging_kw,
        )
        self.row = state.row + 1
        self._state = None

    # ----------------------------------------------------------------- result
    # ----------------------------------------------------------------- result
    def run(self, progress: bool = False) -> SimulationResult:
        """Simulate the remaining minutes and return the result.

        Parameters
        ----------
        progress : bool
            Show a tqdm progress bar.
        """
        if progress:
            from tqdm import tqdm

            with tqdm(total=self.minutes.size, initial=self.row, unit="min") as bar:
                while not self.done:
                    self.step()
                    bar.update(1)
        else:
            while not self.done:
                self.step()
        return self.result()

    def result(self) -> SimulationResult:
        """Build the result from the minutes simulated so far."""
        series = self.recorder.frame()
        if self._carried.size and self.done and len(series):
            # Rides re-offered after the last minute are missed.
            series.loc[series.index[-1], "rides_missed"] += self._carried.size
        slots = self.slot_recorder.frame()
        n = int(self._ride_offsets[self.row]) if self.row else 0
        rides = self.outcomes.frame(n, self.ride_minute, self.ride_origin, self.ride_dest,
                                    self.ride_willing, self.ride_bid)
        metrics = compute_metrics(series, slots, self.station_labels)
        counts = {"read": self.n_requests_read, "in_window": int(self.ride_minute.size),
                  "simulated": n}
        return SimulationResult(self.scenario, series, slots, rides, metrics, counts)


def simulate(scenario: Scenario, *, demand: Any = None, pv: np.ndarray | None = None,
             progress: bool = False,
             on_slot: Callable[[int, Any, Any], Any] | None = None) -> SimulationResult:
    """Simulate one scenario over its window.

    Parameters
    ----------
    scenario : Scenario
        All parameters (:func:`ridecharge.scenario.paper_scenario` for the
        paper's case study).
    demand : Demand, optional
        Ride requests; default the embedded synthetic day(s).
    pv : ndarray, optional
        Normalized PV profile; default the paper preset of the scenario's
        weather.
    progress : bool
        Show a progress bar.
    on_slot : callable, optional
        ``on_slot(minute, instance, result)`` after each solved slot (see
        :class:`Simulation`).

    Returns
    -------
    SimulationResult

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If the demand or the PV profile do not fit the scenario.

    Examples
    --------
    >>> from ridecharge.scenario import paper_scenario
    >>> result = simulate(paper_scenario("case1", "sunny"))
    >>> 0.0 <= result.metrics.qos <= 1.0
    True
    """
    return Simulation(scenario, demand=demand, pv=pv, on_slot=on_slot).run(progress=progress)
