"""The slot game of one fleet and one minute: feasibility tables, candidates, arrays.

Split out of :class:`ridecharge.simulation.Simulation` (issue 14): the
simulation owns the clock, the random streams and the dispatch; this module
owns *which* EV may serve *which* request in a minute and at what cost, as
functions of the fleet's state arrays and of per-scenario lookup tables.

- :func:`slot_tables` builds the :class:`SlotTables` once per scenario
  (minimum SOC per EV area and ride, per EV area and station; radii; the
  ride-sharing path membership).
- :func:`usable_candidates` keeps the EVs with at least one feasible pair,
  found before any (EV, request) array is built.
- :func:`reduce_slot` is the exact reduction of large slots (copies of an
  idle EV, surplus charge requests).
- :func:`sharing_rows` adds the busy EVs that may take a shared rider
  (case 2).
- :func:`slot_arrays` composes them into the cost and feasibility arrays of
  the minute's :class:`~ridecharge.slot.SlotInstance` (:class:`SlotArrays`).

The rules are those of the module docstring of :mod:`ridecharge.simulation`
(SPEC "The case study").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ridecharge.fleet import (
    CHARGING,
    IDLE,
    RIDING,
    TO_PICKUP,
    Fleet,
    path_membership,
    sharing_pickup,
)
from ridecharge.network import Network
from ridecharge.scenario import Scenario

__all__ = [
    "SlotArrays",
    "SlotTables",
    "candidate_pool",
    "may_share",
    "reduce_slot",
    "ride_minutes_left",
    "sharing_rows",
    "slot_arrays",
    "slot_tables",
    "usable_candidates",
]

_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class SlotTables:
    """Per-scenario lookup tables of the slot's feasibility rules (built once).

    Attributes
    ----------
    hops : ndarray of int, shape (A, A)
        Shortest-path hops between areas.
    ride_soc : ndarray, shape (A, A, A)
        Minimum SOC for a ride by (EV area, origin, destination) [kWh]: the
        low threshold and the energy of pickup + trip + fixed minutes, minus
        a round-off margin; ``+inf`` out of the pickup radius, ``-inf`` for a
        fossil fleet.
    station_soc : ndarray, shape (A, S)
        Minimum SOC to take a charge request at each station, by EV area
        [kWh] (edges and fixed minutes at the station); ``+inf`` out of the
        station radius.
    station_hops : ndarray, shape (A, S)
        Hops from each area to each station (the charge cost ``d_ij``).
    charge_cap : float
        Largest SOC that may take a charge request [kWh] (2/3 of the
        capacity in the paper; ``inf`` for a fossil fleet).
    low_soc : float
        Low SOC threshold [kWh].
    uses_energy : bool
        False for the fossil case (no SOC conditions).
    interrupt : bool
        ``Scenario.interrupt_charging``: charging EVs are ride candidates,
        not charge candidates.
    on_path : ndarray of bool or None
        :func:`ridecharge.fleet.path_membership` of the network when ride
        sharing is on.
    pickup_radius_hops : int
        Pickup radius of a ride [hops].
    trip_fixed_minutes : float
        Fixed minutes of a trip at its destination [min].
    seats : int
        Seats per EV.
    max_detour_minutes : float
        Largest detour of a shared pickup [min].
    sharing_rule : str
        ``Scenario.sharing_rule``.
    """

    hops: np.ndarray
    ride_soc: np.ndarray
    station_soc: np.ndarray
    station_hops: np.ndarray
    charge_cap: float
    low_soc: float
    uses_energy: bool
    interrupt: bool
    on_path: np.ndarray | None
    pickup_radius_hops: int
    trip_fixed_minutes: float
    seats: int
    max_detour_minutes: float
    sharing_rule: str


def slot_tables(scenario: Scenario, network: Network, station_area: np.ndarray,
                fleet: Fleet) -> SlotTables:
    """Build the feasibility tables of ``scenario`` on ``network``.

    Parameters
    ----------
    scenario : Scenario
    network : Network
    station_area : ndarray of int, shape (S,)
        Area of each station.
    fleet : Fleet
        The fleet (its energy per driving minute [kWh/min] and edge
        duration [min]).

    Returns
    -------
    SlotTables
        Lookup tables of size ``A**3`` (``A`` areas), fine up to a few
        hundred areas.
    """
    sc = scenario
    fp = sc.fleet
    edge = fleet.edge_minutes
    drive = fleet.drive
    h = np.asarray(network.hops)
    # Minimum SOC for a ride, by (EV area, origin, destination): the low
    # threshold and the energy for pickup + trip + fixed minutes; +inf out
    # of the pickup radius. A fossil fleet has no SOC condition.
    need = drive * (edge * (h[:, :, None] + h[None, :, :]) + fp.trip_fixed_minutes)
    need = np.maximum(need, fp.low_soc_kwh) if sc.uses_energy else np.full_like(need, -np.inf)
    ride_soc = np.where((h <= fp.pickup_radius_hops)[:, :, None], need - _EPS, np.inf)
    # Minimum SOC to reach each station, by EV area (+inf out of the radius).
    d = h[:, station_area]
    # a charge trip drives its edges and the fixed minutes at the station
    reach = (drive * (edge * d + fp.charge_trip_fixed_minutes) - _EPS if sc.uses_energy
             else np.full(d.shape, -np.inf))
    station_soc = np.where(d <= fp.station_radius_hops, reach, np.inf)
    charge_cap = fp.charge_request_max_soc_fraction * fp.battery_kwh + _EPS
    if not sc.uses_energy:
        charge_cap = np.inf
    return SlotTables(
        hops=h,
        ride_soc=ride_soc,
        station_soc=station_soc,
        station_hops=d.astype(float),
        charge_cap=float(charge_cap),
        low_soc=float(fp.low_soc_kwh),
        uses_energy=sc.uses_energy,
        interrupt=sc.interrupt_charging,
        on_path=path_membership(network) if sc.ride_sharing else None,
        pickup_radius_hops=fp.pickup_radius_hops,
        trip_fixed_minutes=fp.trip_fixed_minutes,
        seats=fp.seats,
        max_detour_minutes=sc.max_detour_minutes,
        sharing_rule=sc.sharing_rule,
    )


def candidate_pool(tables: SlotTables, fleet: Fleet) -> np.ndarray:
    """EVs that may be rows of the slot game: idle ones (and charging ones with ``interrupt``)."""
    status = fleet.status
    if tables.interrupt:
        return ((status == IDLE) | (status == CHARGING)).nonzero()[0]
    return (status == IDLE).nonzero()[0]


def usable_candidates(tables: SlotTables, fleet: Fleet, cand: np.ndarray, origin: np.ndarray,
                      dest: np.ndarray, req_station: np.ndarray) -> np.ndarray:
    """The candidates with at least one feasible ride or charge pair this minute.

    Found before any (EV, request) array is built: ``soc >= need_j`` for
    some ride ``j`` exactly when ``soc`` reaches the smallest need of the
    EV's area, and a charge pair exists exactly when the EV may charge at
    one of the stations with requests. The rows and their order are the
    ones the full arrays would keep, so the slot game is unchanged; at city
    scale most idle EVs are unusable (low SOC, out of reach) and the arrays
    stay small.

    Parameters
    ----------
    tables : SlotTables
    fleet : Fleet
    cand : ndarray of int
        Candidate EV indices (order kept).
    origin, dest : ndarray of int
        Areas of the minute's ride requests.
    req_station : ndarray of int
        Station of each charge request.

    Returns
    -------
    ndarray of int
        The usable candidates, in the order of ``cand``.
    """
    if not cand.size:
        return cand
    node = fleet.node[cand]
    soc = fleet.soc[cand]
    keep = np.zeros(cand.size, dtype=bool)
    if origin.size:
        keep |= soc >= tables.ride_soc[:, origin, dest].min(axis=1)[node]
    if req_station.size:
        stations = np.unique(req_station)
        reach = (soc[:, None] >= tables.station_soc[node][:, stations]).any(axis=1)
        reach &= soc <= tables.charge_cap
        if tables.interrupt:
            reach &= fleet.status[cand] == IDLE
        keep |= reach
    return cand if keep.all() else cand[keep]


def reduce_slot(tables: SlotTables, fleet: Fleet, cand: np.ndarray, node: np.ndarray,
                soc: np.ndarray, r_feas: np.ndarray,
                req_station: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """Exact reduction of a large slot: copies of an EV, surplus charge requests.

    Two stationary EVs with the same status, area and feasibility row have
    identical rows in every sweep of the slot game (costs, ``w``, and the
    PUC only rewards assigned pairs), and at most ``deg`` of a class
    (``deg`` = its feasible requests) can be assigned, so the class keeps
    its ``min(count, deg)`` lowest-index EVs. Likewise the charge requests
    of one station are identical columns and at most ``e_s`` (the kept EVs
    that may charge at ``s``) can be served: the station keeps its first
    ``min(q_s, e_s)`` requests, the rest lapse unassigned as any unassigned
    request does. Any optimum of the full assignment maps to one of the
    reduced problem of the same value by exchanges inside a class, so the
    equilibria, the served counts and the certificates are those of the
    full slot; among equal-cost choices the EV picked may differ from the
    unreduced game's.

    Parameters
    ----------
    tables : SlotTables
    fleet : Fleet
    cand : ndarray of int, shape (m,)
        Candidate EVs.
    node : ndarray of int, shape (m,)
        Their areas.
    soc : ndarray, shape (m, 1)
        Their SOC [kWh].
    r_feas : ndarray of bool, shape (m, p)
        Ride feasibility.
    req_station : ndarray of int, shape (q,)
        Station of each charge request.

    Returns
    -------
    keep : ndarray of bool or None
        Rows of ``cand`` kept (``None``: all).
    req_station : ndarray of int
        The kept charge requests (station per request, order kept).
    """
    m = cand.size
    q = req_station.size
    deg = np.count_nonzero(r_feas, axis=1)
    if q:
        f_station = (soc >= tables.station_soc[node]) & (soc <= tables.charge_cap)
        if tables.interrupt:
            f_station &= (fleet.status[cand] == IDLE)[:, None]
        per_station = np.bincount(req_station, minlength=f_station.shape[1])
        deg = deg + f_station @ per_station
    else:
        f_station = np.zeros((m, 0), dtype=bool)
    bits = np.packbits(np.concatenate([r_feas, f_station], axis=1), axis=1)
    head = np.stack([node, fleet.status[cand].astype(np.int64)], axis=1)
    raw = np.ascontiguousarray(np.concatenate([head.view(np.uint8), bits], axis=1))
    cls = np.unique(raw.view(np.dtype((np.void, raw.shape[1]))).ravel(),
                    return_inverse=True)[1].ravel()
    order = np.argsort(cls, kind="stable")
    sorted_cls = cls[order]
    rank = np.empty(m, dtype=np.int64)
    rank[order] = np.arange(m) - np.searchsorted(sorted_cls, sorted_cls)
    keep = rank < deg
    if q:
        reach = np.count_nonzero(f_station[keep], axis=0)
        order = np.argsort(req_station, kind="stable")
        sorted_st = req_station[order]
        col_rank = np.empty(q, dtype=np.int64)
        col_rank[order] = np.arange(q) - np.searchsorted(sorted_st, sorted_st)
        req_station = req_station[col_rank < reach[req_station]]
    return (None if keep.all() else keep), req_station


def may_share(tables: SlotTables, fleet: Fleet) -> np.ndarray:
    """EVs that may take a shared rider now (bool per EV).

    Only willing riders on board, a free seat, and riding on the road
    (``"detour"``, ``"first_half"``) or, with ``"authors"``, holding a ride
    in any phase (to the first pickup, on the road, in the fixed minutes at
    the destination).
    """
    ok = fleet.all_willing & (fleet.occupied < tables.seats)
    if tables.sharing_rule == "authors":
        holding = (fleet.status == RIDING) | (fleet.status == TO_PICKUP)
        return ok & holding & (fleet.moving | fleet.dwelling)
    return ok & fleet.moving & (fleet.status == RIDING)


def ride_minutes_left(tables: SlotTables, fleet: Fleet, evs: np.ndarray) -> np.ndarray:
    """Driving minutes (fixed minutes included) left on the ride of busy EVs [min].

    A moving EV: the rest of its edge, the edges to its target, for an EV
    still going to its first pickup the edges of the trip, then the fixed
    minutes; an EV spending its fixed minutes: what is left of them.
    """
    left = fleet.event[evs] - fleet.clock
    edge = fleet.edge_minutes
    hops = tables.hops
    road = left + edge * hops[fleet.nxt[evs], fleet.target[evs]]
    road += np.where(fleet.status[evs] == TO_PICKUP,
                     edge * hops[fleet.target[evs], fleet.ride_dest[evs]], 0)
    road += tables.trip_fixed_minutes
    return np.where(fleet.moving[evs], road, np.where(fleet.dwelling[evs], left, 0))


def sharing_rows(tables: SlotTables, fleet: Fleet, willing: np.ndarray, origin: np.ndarray,
                 dest: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """Busy EVs that may take a shared rider now.

    Parameters
    ----------
    tables : SlotTables
        Built with ride sharing on (``on_path`` set).
    fleet : Fleet
    willing : ndarray of bool, shape (p,)
        Willingness to share of the minute's riders.
    origin, dest : ndarray of int, shape (p,)
        Their areas.

    Returns
    -------
    tuple or None
        ``(evs, cost, feasible, detour)``: the busy EVs with a feasible
        shared pickup, hops along the route to each pickup, feasibility
        (``evs.size x p``) and each pair's detour [min]; ``None`` if there
        is none.

    Raises
    ------
    RuntimeError
        If ``tables`` were built without ride sharing.
    """
    if not np.count_nonzero(willing):
        return None
    wanted = np.zeros(tables.hops.shape[0], dtype=bool)
    wanted[dest[willing]] = True
    busy = (may_share(tables, fleet) & wanted[fleet.ride_dest]).nonzero()[0]
    if not busy.size:
        return None
    if tables.on_path is None:  # built whenever sharing is on
        raise RuntimeError("sharing rows requested by a simulation built without ride sharing")
    f_s, c_s, detour = sharing_pickup(fleet, busy, origin, dest, tables.on_path,
                                      tables.max_detour_minutes, tables.sharing_rule)
    f_s &= willing
    f_s &= c_s <= tables.pickup_radius_hops
    if tables.uses_energy:
        s_b = fleet.soc[busy]
        f_s &= (s_b >= tables.low_soc)[:, None]
        # exact energy test on each pair's own detour (never a bound of the rule)
        need = fleet.drive * (ride_minutes_left(tables, fleet, busy)[:, None] + detour) - _EPS
        f_s &= s_b[:, None] >= need
    keep = f_s.any(axis=1)
    if not np.count_nonzero(keep):
        return None
    return busy[keep], c_s[keep], f_s[keep], detour[keep]


@dataclass(frozen=True, eq=False)
class SlotArrays:
    """Cost and feasibility arrays of one minute's slot game (before incentives).

    Attributes
    ----------
    cand : ndarray of int
        EV index of each candidate position: the ``n_base`` stationary
        candidates, then the busy EVs that may share.
    n_base : int
        Number of stationary candidates (positions ``>= n_base`` are
        sharing rows).
    rows : ndarray of int, shape (m,)
        Positions in ``cand`` of the game's rows (the candidates with a
        feasible pair), increasing.
    ride_cost : ndarray, shape (m, p)
        Hops EV -> pickup (along the route for a sharing row).
    ride_feasible : ndarray of bool, shape (m, p)
    charge_cost : ndarray, shape (m, q)
        Hops EV -> station.
    charge_feasible : ndarray of bool, shape (m, q)
    occupied : ndarray or None, shape (m,)
        Occupied seats of each row (``None`` without sharing rows).
    detour : ndarray or None
        Detour [min] of each (sharing EV, ride) pair, by sharing position
        ``cand_position - n_base``.
    req_station : ndarray of int, shape (q,)
        Station of each charge request kept (after the reduction).
    """

    cand: np.ndarray
    n_base: int
    rows: np.ndarray
    ride_cost: np.ndarray
    ride_feasible: np.ndarray
    charge_cost: np.ndarray
    charge_feasible: np.ndarray
    occupied: np.ndarray | None
    detour: np.ndarray | None
    req_station: np.ndarray


def slot_arrays(tables: SlotTables, fleet: Fleet, cand: np.ndarray, origin: np.ndarray,
                dest: np.ndarray, willing: np.ndarray | None, req_station: np.ndarray, *,
                reduce_min_entries: float) -> SlotArrays:
    """The minute's slot arrays from its usable candidates and requests.

    Parameters
    ----------
    tables : SlotTables
    fleet : Fleet
    cand : ndarray of int
        Usable stationary candidates (:func:`usable_candidates`), in row order.
    origin, dest : ndarray of int, shape (p,)
        Areas of the ride requests.
    willing : ndarray of bool or None
        Willingness of the riders; ``None``: no ride sharing this minute.
    req_station : ndarray of int, shape (q,)
        Station of each charge request.
    reduce_min_entries : float
        Reduce the slot exactly (:func:`reduce_slot`) when
        ``cand.size * (p + q)`` reaches this (``0``: always, ``inf``: never).

    Returns
    -------
    SlotArrays
        ``rows`` is empty when no candidate has a feasible pair.
    """
    status = fleet.status
    p = origin.size
    q = req_station.size
    node_c = fleet.node[cand]
    soc_c = fleet.soc[cand][:, None]
    # per-area rows first (A x p), then one row gather per EV: the same values as
    # indexing the (A, A, A) table per (EV, ride), at a fraction of the cost
    c_ride = tables.hops[:, origin][node_c]
    r_feas = soc_c >= tables.ride_soc[:, origin, dest][node_c]
    if cand.size * (p + q) >= reduce_min_entries:
        keep, req_station = reduce_slot(tables, fleet, cand, node_c, soc_c, r_feas, req_station)
        q = req_station.size
        if keep is not None:
            cand, node_c, soc_c = cand[keep], node_c[keep], soc_c[keep]
            c_ride, r_feas = c_ride[keep], r_feas[keep]
    n_base = cand.size
    detour = None
    occupied = None
    if willing is not None and p:
        shared = sharing_rows(tables, fleet, willing, origin, dest)
        if shared is not None:
            busy, c_s, f_s, detour = shared
            cand = np.concatenate([cand, busy])
            c_ride = np.concatenate([c_ride, c_s])
            r_feas = np.concatenate([r_feas, f_s])
            occupied = np.zeros(cand.size)
            occupied[n_base:] = fleet.occupied[busy]

    if q:
        # per-area columns of the requests' stations, then one row gather per EV
        c_feas = soc_c >= tables.station_soc[:, req_station][node_c]
        c_feas &= soc_c <= tables.charge_cap
        if tables.interrupt:
            c_feas &= (status[cand[:n_base]] == IDLE)[:, None]
        d_cost = tables.station_hops[:, req_station][node_c]
        extra = cand.size - n_base
        if extra:
            d_cost = np.concatenate([d_cost, np.zeros((extra, q))])
            c_feas = np.concatenate([c_feas, np.zeros((extra, q), dtype=bool)])
        usable = r_feas.any(axis=1) | c_feas.any(axis=1)
    else:
        d_cost = np.zeros((cand.size, 0))
        c_feas = d_cost.astype(bool)
        usable = r_feas.any(axis=1)
    rows = usable.nonzero()[0]
    if 0 < rows.size < cand.size:
        r_feas = r_feas[rows]
        c_feas = c_feas[rows]
        c_ride = c_ride[rows]
        d_cost = d_cost[rows]
        if occupied is not None:
            occupied = occupied[rows]
    return SlotArrays(cand=cand, n_base=n_base, rows=rows, ride_cost=c_ride.astype(float),
                      ride_feasible=r_feas, charge_cost=d_cost, charge_feasible=c_feas,
                      occupied=occupied, detour=detour, req_station=req_station)

