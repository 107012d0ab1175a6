"""The embedded default demand: a synthetic, seeded weekday of ride requests.

:func:`synthetic_day` is the demand of every run that names no file. It is
*synthetic*, not TLC data: a stylised weekday model calibrated to the paper,
about 2 480 requests 06:00-24:00 in the 9 areas (about 2 676 on a full
second day of the 42-hour run) and the paper's business-as-usual quality of
service. :func:`synthetic_minute_weights`, :func:`synthetic_commute_share`
and :func:`synthetic_od_matrix` are its parts, also used by the city-scale
scenarios (:mod:`ridecharge.city`).

The model
---------
A documented stylised model with hand-set parameters (module constants),
not a fit to trip records:

1. *When.* Each 06:00–24:00 day holds exactly ``n_per_day`` requests, shared
   out over the clock hours in proportion to :data:`SYNTHETIC_HOURLY_WEIGHTS`
   (largest remainder, so a day follows the shape hour by hour); minutes
   within an hour are a multinomial draw with the interpolated minute
   weights (:func:`synthetic_minute_weights`). The shape has a weak morning
   plateau and a marked evening peak at 17–20 h.
2. *Where.* A request is a commute trip with the probability
   :func:`synthetic_commute_share` of its minute (0.1–0.3 at 07–11 h,
   0.2–0.6 at 16–21 h, 0 otherwise), else a gravity trip:

   - gravity: ``P[o, d] ∝ w_o w_d exp(-0.35 hops(o, d))``, symmetric, with
     :data:`SYNTHETIC_AREA_WEIGHTS` making the northern areas 9, 8 and 6
     the busiest;
   - commute: ``P[o, d] ∝ home_o work_d`` (``o != d``, no distance decay)
     before 12:00, its transpose from 12:00, with
     :data:`SYNTHETIC_HOME_WEIGHTS` and :data:`SYNTHETIC_WORK_WEIGHTS`: in
     the morning the flows run toward the business areas (1 Financial
     District most, then 8, 6, 9) and in the evening away from them, so area
     1 is a morning destination and an evening origin.

   Trips average about 1.37 hops, 16 % inside one area (the uncalibrated
   first version: 1.11 hops, 24 %, and a flatter evening). Networks with
   another number of areas than 9 get the gravity part alone, with equal
   area weights.

Calibration. With that earlier, easier day the simulated BAU missed no ride
(QoS 100 %) where the paper reports 94.5 % on the TLC day. The hop decay,
the evening peak and the commute shares were tuned by hand until the
paper preset's BAU reproduced the paper's BAU: ``python -m
ridecharge.analysis.calibrate_demand --seeds 40`` (BAU, random initial SOC, the
preset's demand day ``demand_seed=0``) gives QoS 94.7 % ± 0.3 (95 % CI;
paper 94.5 %), about 130 missed rides per day, 95 % of them between 17:00
and 21:00 (paper: mostly 18:00–20:00) and a BAU charging peak at 13–16 h
(paper 13–17 h); ``--demand-from-seed --seeds 60`` (a new demand day per
seed) gives 94.2 % ± 0.4; ``--end 2880 --seeds 20`` (the 42-hour run) misses
about 270 rides (paper 450). Case 1 and case 2 were not tuned (see the
script's output for them).
"""

from __future__ import annotations

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.demand.core import (
    MINUTES_PER_DAY,
    PAPER_DAY_END_MINUTE,
    PAPER_DAY_START_MINUTE,
    Demand,
    _check_window,
)
from ridecharge.network import Network, paper_network

__all__ = [
    "SYNTHETIC_AREA_WEIGHTS",
    "SYNTHETIC_COMMUTE_SHARE",
    "SYNTHETIC_HOME_WEIGHTS",
    "SYNTHETIC_HOP_DECAY",
    "SYNTHETIC_HOURLY_WEIGHTS",
    "SYNTHETIC_WORK_WEIGHTS",
    "synthetic_commute_share",
    "synthetic_day",
    "synthetic_minute_weights",
    "synthetic_od_matrix",
]

#: Stylised relative request rate per clock hour (index 0 = 00:00–01:00) of a
#: weekday in lower Manhattan: low early morning, a morning ramp to a plateau
#: from 08 h, a slowly rising afternoon and a marked evening peak at 17–20 h
#: (maximum 18–19 h), then a decline to midnight. A designed shape, not data,
#: tuned with the OD parameters below (see the module docstring); the 00–06 h
#: share (about 8 % of the 06–24 h weight) is set so that a full day holds
#: about 2 676 requests when 06–24 h holds 2 480, as in the paper's 42-hour run.
SYNTHETIC_HOURLY_WEIGHTS: tuple[float, ...] = (
    2.6, 1.6, 1.0, 0.7, 0.5, 0.7,  # 00-06 h
    2.2, 3.8, 4.8, 5.0, 4.8, 4.9,  # 06-12 h
    5.2, 5.3, 5.5, 5.6, 5.8, 7.0,  # 12-18 h
    8.3, 7.6, 6.2, 5.4, 5.0, 4.2,  # 18-24 h
)  # fmt: skip

#: Stylised relative trip volume of the paper's 9 areas (index = area - 1) in
#: the gravity part of the OD model: the northern areas busiest (9 Midtown
#: South / Murray Hill / Kips Bay, 8 Penn Station / Garment District / West
#: Chelsea, 6 Flatiron / Union Sq / East Chelsea), 3 (Chinatown / Lower East
#: Side) quietest. A rough guess from the activity of their taxi zones, not
#: fitted to data.
SYNTHETIC_AREA_WEIGHTS: tuple[float, ...] = (0.9, 0.9, 0.45, 1.1, 0.8, 1.3, 0.8, 1.4, 1.6)

#: Gravity-model decay per hop [1/hop]: the gravity OD weight is
#: ``w_o * w_d * exp(-SYNTHETIC_HOP_DECAY * hops(o, d))`` (intra-area trips have 0 hops).
SYNTHETIC_HOP_DECAY = 0.35

#: Commute model, "home" end (index = area - 1): relative weight of each area
#: as the residential end of a commute trip (high for 3 Chinatown / LES, 5 East
#: Village, 7 Gramercy / Stuyvesant Town, 4 West Village; low for the business
#: districts 1 and 8). Stylised, not data.
SYNTHETIC_HOME_WEIGHTS: tuple[float, ...] = (0.3, 0.8, 1.0, 1.0, 1.2, 0.5, 1.2, 0.4, 0.8)

#: Commute model, "work" end (index = area - 1): relative weight of each area
#: as the business end of a commute trip (1 Financial District highest, then
#: 8 Penn Station / Garment District, 6 Flatiron and 9 Midtown South).
#: Stylised, not data.
SYNTHETIC_WORK_WEIGHTS: tuple[float, ...] = (1.5, 0.6, 0.2, 0.4, 0.2, 1.0, 0.3, 1.3, 1.0)

#: Share of the requests that are commute trips, per clock hour (index 0 =
#: 00:00–01:00), interpolated to minutes like :data:`SYNTHETIC_HOURLY_WEIGHTS`.
#: Before 12:00 commutes run home -> work (morning, toward the business
#: areas), from 12:00 work -> home (evening, away from them); the evening
#: commute is stronger than the morning one. Stylised, not data.
SYNTHETIC_COMMUTE_SHARE: tuple[float, ...] = (
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  # 00-06 h
    0.0, 0.2, 0.3, 0.25, 0.1, 0.0,  # 06-12 h
    0.0, 0.0, 0.0, 0.0, 0.2, 0.5,  # 12-18 h
    0.6, 0.5, 0.3, 0.0, 0.0, 0.0,  # 18-24 h
)  # fmt: skip

#: Minute of the day [min] from which commute trips run work -> home.
_COMMUTE_TURN_MINUTE = 720


def _hourly_to_minutes(hourly: tuple[float, ...]) -> np.ndarray:
    """Hourly values placed at mid-hour, interpolated linearly (periodically) to 1440 minutes."""
    values = np.asarray(hourly, dtype=float)
    centres = np.arange(-1, 25) * 60 + 30
    return np.interp(np.arange(MINUTES_PER_DAY), centres, np.r_[values[-1], values, values[0]])


def _apportion(total: int, weights: np.ndarray) -> np.ndarray:
    """Split ``total`` into integers proportional to ``weights`` (largest remainder, ties first)."""
    exact = total * weights / weights.sum()
    counts = np.floor(exact).astype(np.int64)
    rest = total - int(counts.sum())
    counts[np.argsort(counts - exact, kind="stable")[:rest]] += 1
    return counts


def synthetic_minute_weights() -> np.ndarray:
    """Relative request rate of each minute of the day, shape (1440,), sums to 1.

    :data:`SYNTHETIC_HOURLY_WEIGHTS` placed at the middle of each hour and
    interpolated linearly (periodically across midnight) to every minute.
    """
    weights = _hourly_to_minutes(SYNTHETIC_HOURLY_WEIGHTS)
    return weights / weights.sum()


def synthetic_commute_share() -> np.ndarray:
    """Share of commute trips in each minute of the day, shape (1440,), in [0, 1].

    :data:`SYNTHETIC_COMMUTE_SHARE` placed at the middle of each hour and
    interpolated linearly (periodically across midnight) to every minute.
    """
    return _hourly_to_minutes(SYNTHETIC_COMMUTE_SHARE)


def _commute_matrix(evening: bool) -> np.ndarray:
    """Commute OD probabilities of the 9 areas: home -> work, transposed in the evening."""
    od = np.outer(SYNTHETIC_HOME_WEIGHTS, SYNTHETIC_WORK_WEIGHTS)
    np.fill_diagonal(od, 0.0)
    od = od.T if evening else od
    return od / od.sum()


def synthetic_od_matrix(
    network: Network | None = None,
    area_weights: tuple[float, ...] | np.ndarray | None = None,
    hop_decay: float = SYNTHETIC_HOP_DECAY,
    *,
    minute_of_day: int | None = None,
) -> np.ndarray:
    """Origin–destination probabilities of the synthetic day, shape (n, n), sums to 1.

    Without ``minute_of_day``: the symmetric gravity part,
    ``G[o, d] ∝ w_o * w_d * exp(-hop_decay * hops[o, d])``; intra-area
    trips (0 hops) are allowed.

    With ``minute_of_day`` ``m`` on a 9-area network (the paper's areas):
    the mixture ``(1 - c(m)) G + c(m) K(m)`` with ``c`` the commute share
    (:func:`synthetic_commute_share`) and ``K`` the commute trips,
    ``K[o, d] ∝ home_o * work_d`` for ``o != d``
    (:data:`SYNTHETIC_HOME_WEIGHTS`, :data:`SYNTHETIC_WORK_WEIGHTS`; no
    distance decay, no intra-area commute) before 12:00 and its transpose
    (work -> home) from 12:00. Other networks have no commute part.

    Parameters
    ----------
    network : Network, optional
        Default :func:`ridecharge.network.paper_network`.
    area_weights : array_like of float, optional
        Relative volume per area in the gravity part, >= 0 with a positive
        sum. Default :data:`SYNTHETIC_AREA_WEIGHTS` on a 9-area network,
        equal weights on any other network.
    hop_decay : float, default SYNTHETIC_HOP_DECAY
        Decay per hop of the gravity part [1/hop], >= 0.
    minute_of_day : int, optional
        Minute of the day in ``0..1439`` [min] (absolute minutes are taken
        modulo 1440); ``None`` returns the gravity part alone.

    Raises
    ------
    InvalidInputError
        If the weights have the wrong length, a negative or non-finite
        value, or a zero sum, ``hop_decay`` is negative, or
        ``minute_of_day`` is not a non-negative integer.

    Examples
    --------
    >>> morning = synthetic_od_matrix(minute_of_day=8 * 60 + 30)
    >>> bool(morning[:, 0].sum() > morning[0, :].sum())  # area 1 attracts in the morning
    True
    """
    net = paper_network() if network is None else network
    paper_areas = net.n_areas == len(SYNTHETIC_AREA_WEIGHTS)
    if area_weights is None:
        area_weights = SYNTHETIC_AREA_WEIGHTS if paper_areas else np.ones(net.n_areas)
    w = np.asarray(area_weights, dtype=float)
    if w.shape != (net.n_areas,):
        raise InvalidInputError(
            f"area_weights must have one value per area ({net.n_areas}), got shape {w.shape}."
        )
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
        raise InvalidInputError(
            f"area_weights must be finite, >= 0 and not all 0, got {w.tolist()}."
        )
    if not (np.isfinite(hop_decay) and hop_decay >= 0):
        raise InvalidInputError(f"hop_decay must be >= 0 [1/hop], got {hop_decay!r}.")
    od = np.outer(w, w) * np.exp(-hop_decay * net.hops)
    od /= od.sum()
    if minute_of_day is None:
        return od
    if (
        isinstance(minute_of_day, bool)
        or not isinstance(minute_of_day, int | np.integer)
        or minute_of_day < 0
    ):
        raise InvalidInputError(
            f"minute_of_day must be an integer >= 0 [min], got {minute_of_day!r}."
        )
    if not paper_areas:
        return od
    minute = int(minute_of_day) % MINUTES_PER_DAY
    share = synthetic_commute_share()[minute]
    commute = _commute_matrix(evening=minute >= _COMMUTE_TURN_MINUTE)
    return (1.0 - share) * od + share * commute


def synthetic_day(
    seed: int | np.random.Generator | np.random.SeedSequence = 0,
    *,
    days: int = 1,
    start_minute: int = PAPER_DAY_START_MINUTE,
    end_minute: int = PAPER_DAY_END_MINUTE,
    n_per_day: int = 2480,
    network: Network | None = None,
    area_weights: tuple[float, ...] | np.ndarray | None = None,
) -> Demand:
    """The embedded default demand: a **synthetic**, seeded weekday of ride requests.

    Not TLC data. The rate follows the stylised weekday shape
    :data:`SYNTHETIC_HOURLY_WEIGHTS` (see :func:`synthetic_minute_weights`)
    and trips follow the time-of-day OD model of :func:`synthetic_od_matrix`
    (gravity plus, on the paper's 9 areas, morning and evening commutes).
    The parameters were tuned so that the simulated business-as-usual case
    reproduces the paper's BAU quality of service (module docstring).

    The simulated window is ``[start_minute, end_minute + 1440 * (days - 1))``
    in absolute minutes since 00:00 of day 0 (``days=2`` with the defaults
    is the paper's 42-hour run, 06:00 of day 0 to 24:00 of day 1). The
    window is cut at midnights; the part of day ``k`` gets exactly
    ``round(n_per_day * W_part / W_paper)`` requests, where ``W`` sums the
    minute weights and ``W_paper`` is the weight of 06:00–24:00 — so every
    06:00–24:00 day holds exactly ``n_per_day`` requests and a full
    00:00–24:00 day about 8 % more. Within a part, minutes are a
    multinomial draw with the minute weights; then each request is a commute
    trip with the probability :func:`synthetic_commute_share` of its minute
    (0 on other networks) and draws its (origin, destination) pair from the
    commute or the gravity matrix. Every day uses fresh draws from the same
    generator.

    Parameters
    ----------
    seed : int or numpy.random.Generator or numpy.random.SeedSequence, default 0
        Same seed, same requests, bit for bit.
    days : int, default 1
        Number of days the window spans, >= 1.
    start_minute, end_minute : int, default 360, 1440
        Window start (absolute) and end (absolute for ``days=1``) [min].
    n_per_day : int, default 2480
        Requests between 06:00 and 24:00 of each day (the paper's TLC day
        sub-sampled 1/8 has about 2 480), >= 0.
    network : Network, optional
        Network whose hop distances drive the OD model (default: the paper's).
    area_weights : array_like of float, optional
        Gravity-part weights, see :func:`synthetic_od_matrix`.

    Returns
    -------
    Demand
        Sorted by minute; ``source`` records the call.

    Raises
    ------
    InvalidInputError
        If ``days < 1``, ``n_per_day < 0``, the window is empty or negative,
        or the OD parameters are invalid.

    Examples
    --------
    >>> d = synthetic_day(0)
    >>> len(d), int(d.minute.min()) >= 360, int(d.minute.max()) < 1440
    (2480, True, True)
    """
    if isinstance(days, bool) or not isinstance(days, int | np.integer) or days < 1:
        raise InvalidInputError(f"days must be an integer >= 1, got {days!r}.")
    if isinstance(n_per_day, bool) or not isinstance(n_per_day, int | np.integer) or n_per_day < 0:
        raise InvalidInputError(f"n_per_day must be an integer >= 0, got {n_per_day!r}.")
    start, end = _check_window(start_minute, end_minute + MINUTES_PER_DAY * (int(days) - 1))
    gravity = synthetic_od_matrix(network, area_weights)
    n_areas = gravity.shape[0]
    weights = synthetic_minute_weights()
    reference = weights[PAPER_DAY_START_MINUTE:PAPER_DAY_END_MINUTE].sum()
    gen = np.random.default_rng(seed)

    minute_parts = []
    for day in range(start // MINUTES_PER_DAY, (end - 1) // MINUTES_PER_DAY + 1):
        lo = max(start, day * MINUTES_PER_DAY)
        hi = min(end, (day + 1) * MINUTES_PER_DAY)
        part = weights[lo - day * MINUTES_PER_DAY : hi - day * MINUTES_PER_DAY]
        count = int(np.round(n_per_day * part.sum() / reference))
        # Hour by hour: each clock hour gets its share of the count (largest remainder),
        # so that a day follows the designed shape without Poisson-sized swings at the
        # evening peak; minutes within an hour are a multinomial draw.
        hour = (np.arange(lo, hi) - day * MINUTES_PER_DAY) // 60
        hour_weight = np.bincount(hour - hour[0], weights=part)
        per_hour = _apportion(count, hour_weight)
        per_minute = np.zeros(part.size, dtype=np.int64)
        for k, n_hour in enumerate(per_hour):
            rows = hour - hour[0] == k
            per_minute[rows] = gen.multinomial(n_hour, part[rows] / part[rows].sum())
        minute_parts.append(np.repeat(np.arange(lo, hi), per_minute))
    minute = np.concatenate(minute_parts)

    # Mixture draw: which component (gravity, morning or evening commute), then the pair.
    of_day = minute % MINUTES_PER_DAY
    commute = gen.random(minute.size) < (
        synthetic_commute_share()[of_day] if n_areas == len(SYNTHETIC_AREA_WEIGHTS) else 0.0
    )
    component = np.where(commute, np.where(of_day < _COMMUTE_TURN_MINUTE, 1, 2), 0)
    matrices = [gravity]
    if commute.any():
        matrices += [_commute_matrix(evening=False), _commute_matrix(evening=True)]
    uniform = gen.random(minute.size)
    pair = np.empty(minute.size, dtype=np.int64)
    for k, od in enumerate(matrices):
        rows = component == k
        cumulative = np.cumsum(od.ravel())
        pair[rows] = np.searchsorted(cumulative / cumulative[-1], uniform[rows], side="right")
    return Demand(
        minute,
        pair // n_areas,
        pair % n_areas,
        source=(
            f"synthetic(seed={seed if isinstance(seed, int | np.integer) else 'rng'}, "
            f"days={days}, start_minute={start_minute}, end_minute={end_minute}, "
            f"n_per_day={n_per_day})"
        ),
    )
