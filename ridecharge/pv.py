"""Normalized photovoltaic (PV) profiles of one day.

A PV profile is an array of 1440 values, one per minute of the day (index 0
= 00:00 local clock time), in ``[0, 1]``: the output of a PV plant divided
by its peak. Station ``s`` then produces ``P_ref,s(t) = peak_s * pv(t)``
[kW] (SPEC, "Charge requests").

Three sources:

* :func:`paper_profile` — the **paper preset**: a compact parametric curve
  per weather scenario (:data:`WEATHERS`) whose parameters were fitted to
  the authors' normalized minute profiles (their ``PV_norm.csv``, columns
  ``Sunny``, ``Cloud am``, ``Cloud pm``) by ``ridecharge/analysis/fit_pv.py``. Only the
  fitted parameters are embedded (:data:`PAPER_PROFILES`), not the data.
* :func:`pvlib_profile` — pvlib clear-sky irradiance for a place and date,
  with the cloud scenarios applied as the preset's cloud modulation.
* :func:`load_profile_csv` — a user's own per-minute or hourly profile.

The parametric family (see :class:`ParametricProfile`) is a clear-sky-like
bell times a smooth modulation made of a few Gaussian windows,

.. math::

    f(t) = \\sin\\!\\big(\\pi\\,\\mathrm{clip}(\\tfrac{t - t_r}{t_s - t_r}, 0, 1)\\big)^k
           \\cdot \\max\\!\\big(0,\\; 1 + \\textstyle\\sum_j a_j
           e^{-(t - c_j)^2 / (2 \\sigma_j^2)}\\big),

normalized so that its maximum over the 1440 minutes is 1; ``t`` is the
clock time in hours. All three weather scenarios share the same bell (the
sunny day's sunrise, sunset and exponent), so each scenario's windows
describe how that day's sky modulated the clear-sky-like bell; a negative
amplitude is a cloud, a positive one compensates where the measured day was
brighter than the bell.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from os import PathLike
from types import MappingProxyType

import numpy as np
import pandas as pd

from gnep.exceptions import InvalidInputError

__all__ = [
    "MINUTES_PER_DAY",
    "PAPER_PROFILES",
    "WEATHERS",
    "ParametricProfile",
    "Window",
    "cloud_modulation",
    "daily_energy_hours",
    "hourly_means",
    "load_profile_csv",
    "paper_profile",
    "pvlib_profile",
]

#: Number of minutes in a profile (one day).
MINUTES_PER_DAY = 1440

#: The paper's weather scenarios: sunny, cloudy morning, cloudy afternoon.
WEATHERS: tuple[str, ...] = ("sunny", "cloudy_am", "cloudy_pm")

_CLOCK_HOURS = np.arange(MINUTES_PER_DAY) / 60.0


def _set_finite_floats(obj: object, names: tuple[str, ...], owner: str) -> None:
    """Store each field of a frozen dataclass as a float; raise if one is not finite."""
    for name in names:
        value = float(getattr(obj, name))
        if not np.isfinite(value):
            raise InvalidInputError(f"{owner}.{name} must be finite, got {value!r}.")
        object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Window:
    """One Gaussian window of a PV modulation.

    Parameters
    ----------
    amplitude : float
        Relative change at the centre [-]; negative for a cloud.
    center_hour : float
        Centre of the window, clock time [h].
    width_hours : float
        Standard deviation of the Gaussian [h], > 0.

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if a value is not finite or ``width_hours <= 0``.
    """

    amplitude: float
    center_hour: float
    width_hours: float

    def __post_init__(self) -> None:
        _set_finite_floats(self, ("amplitude", "center_hour", "width_hours"), "Window")
        if self.width_hours <= 0:
            raise InvalidInputError(
                f"Window.width_hours must be > 0 [h], got {self.width_hours!r}."
            )

    def __call__(self, hours: np.ndarray) -> np.ndarray:
        """Window value ``amplitude * exp(-(t - c)^2 / (2 w^2))`` at ``hours`` [h]."""
        z = (np.asarray(hours, dtype=float) - self.center_hour) / self.width_hours
        return self.amplitude * np.exp(-0.5 * z * z)


@dataclass(frozen=True)
class ParametricProfile:
    """Clear-sky-like bell times a Gaussian-window modulation.

    Parameters
    ----------
    sunrise_hour : float
        Clock time where the bell starts [h].
    sunset_hour : float
        Clock time where the bell ends [h], > ``sunrise_hour``.
    exponent : float
        Bell exponent ``k`` [-], > 0 (larger is narrower).
    windows : tuple of Window, default ()
        Modulation windows; the modulation is ``max(0, 1 + sum(windows))``.

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if the times are not finite, ``sunset_hour <= sunrise_hour``, or
        ``exponent <= 0``.

    Examples
    --------
    >>> p = ParametricProfile(6.0, 18.0, 1.0)
    >>> float(p.profile()[12 * 60])
    1.0
    """

    sunrise_hour: float
    sunset_hour: float
    exponent: float
    windows: tuple[Window, ...] = field(default=())

    def __post_init__(self) -> None:
        _set_finite_floats(self, ("sunrise_hour", "sunset_hour", "exponent"), "ParametricProfile")
        if self.sunset_hour <= self.sunrise_hour:
            raise InvalidInputError(
                f"ParametricProfile.sunset_hour ({self.sunset_hour}) must be later than "
                f"sunrise_hour ({self.sunrise_hour})."
            )
        if self.exponent <= 0:
            raise InvalidInputError(
                f"ParametricProfile.exponent must be > 0, got {self.exponent!r}."
            )
        windows = tuple(self.windows)
        for k, window in enumerate(windows):
            if not isinstance(window, Window):
                raise InvalidInputError(
                    f"ParametricProfile.windows[{k}] must be a Window, got {window!r}."
                )
        object.__setattr__(self, "windows", windows)

    def bell(self, hours: np.ndarray = _CLOCK_HOURS) -> np.ndarray:
        """Clear-sky-like bell at clock times ``hours`` [h], values in [0, 1]."""
        x = (np.asarray(hours, dtype=float) - self.sunrise_hour) / (
            self.sunset_hour - self.sunrise_hour
        )
        day = (x > 0.0) & (x < 1.0)
        # exactly 0 outside the day (sin(pi) is 1e-16, not 0)
        return np.where(day, np.sin(np.pi * np.where(day, x, 0.5)) ** self.exponent, 0.0)

    def modulation(self, hours: np.ndarray = _CLOCK_HOURS) -> np.ndarray:
        """Modulation ``max(0, 1 + sum_j window_j(t))`` at ``hours`` [h] (>= 0)."""
        hours = np.asarray(hours, dtype=float)
        total = np.ones_like(hours)
        for window in self.windows:
            total = total + window(hours)
        return np.maximum(total, 0.0)

    def profile(self) -> np.ndarray:
        """Per-minute profile of the day normalized to peak 1, shape (1440,).

        Raises
        ------
        InvalidInputError
            (a ``ValueError``) if the modulation removes all sunlight (the profile is 0 everywhere).
        """
        raw = self.bell() * self.modulation()
        return _normalize_peak(raw, "ParametricProfile")


def _normalize_peak(raw: np.ndarray, what: str) -> np.ndarray:
    peak = float(np.max(raw))
    if not peak > 0:
        raise InvalidInputError(
            f"{what}: the profile is zero all day; it cannot be normalized to peak 1."
        )
    out = raw / peak
    out.setflags(write=False)
    return out


# Fitted by ridecharge/analysis/fit_pv.py to the authors' PV_norm.csv (per-minute,
# 00:00-23:59; columns Sunny, Cloud am, Cloud pm), weighted least squares on
# minutes, hourly means and daily energy. Achieved daily-energy error and
# hourly-means correlation are listed in the docstring of `paper_profile`.
_PAPER_BELL = {"sunrise_hour": 6.2294, "sunset_hour": 19.7237, "exponent": 1.5416}
_PAPER_WINDOWS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "sunny": (
        (-0.4103, 11.6823, 1.6549),
        (-0.3191, 15.5819, 0.9864),
        (-1.5000, 13.7476, 0.5650),
        (1.4359, 13.7413, 0.5094),
    ),
    "cloudy_am": (
        (-1.5000, 12.2310, 1.1046),
        (-1.4335, 18.2486, 2.7108),
        (-0.9000, 7.4392, 3.9997),
        (0.7153, 12.9097, 0.6833),
        (0.8480, 11.7807, 0.7140),
        (0.5216, 18.0273, 1.4031),
    ),
    "cloudy_pm": (
        (-0.0197, 15.5984, 0.2907),
        (-0.9630, 18.2388, 4.0000),
        (-0.9135, 8.0226, 3.3136),
        (-1.1499, 13.0593, 1.3422),
        (1.5000, 12.9841, 1.0545),
        (-0.6011, 12.9407, 0.8745),
    ),
}

#: The paper preset: one :class:`ParametricProfile` per weather in
#: :data:`WEATHERS`, fitted to the authors' ``PV_norm.csv`` (see module
#: docstring and ``ridecharge/analysis/fit_pv.py``).
PAPER_PROFILES: Mapping[str, ParametricProfile] = MappingProxyType(
    {
        weather: ParametricProfile(
            **_PAPER_BELL, windows=tuple(Window(*w) for w in _PAPER_WINDOWS[weather])
        )
        for weather in WEATHERS
    }
)


def _check_weather(weather: str) -> str:
    if weather not in WEATHERS:
        raise InvalidInputError(f"weather must be one of {list(WEATHERS)}, got {weather!r}.")
    return weather


def paper_profile(weather: str = "sunny") -> np.ndarray:
    """The paper's normalized PV profile of one day (fitted preset).

    Parameters
    ----------
    weather : {"sunny", "cloudy_am", "cloudy_pm"}, default "sunny"
        Weather scenario (sunny, cloudy morning, cloudy afternoon).

    Returns
    -------
    ndarray of float, shape (1440,)
        ``pv[t]`` for minute ``t`` of the day (0 = 00:00), in [0, 1], peak 1,
        read-only.

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if ``weather`` is not in :data:`WEATHERS`.

    Notes
    -----
    Parameters in :data:`PAPER_PROFILES`, fitted by ``ridecharge/analysis/fit_pv.py``
    to the authors' ``PV_norm.csv``. Against that file, the daily energy
    differs by -0.27 % (sunny), +0.16 % (cloudy_am) and +0.14 % (cloudy_pm),
    and the correlation of the 24 hourly means is 0.99992, 0.99922 and
    0.99980 (SPEC asks for 1 % and 0.99).

    The sunny profile has a sharp bump around 13:40 (0.84 at 13:00, its peak
    1.0 at 13:42, 0.82 at 14:20, after a lower local maximum of 0.85 at
    12:20): it is not a fitting artefact but the fit of a bright spell in the
    authors' sunny data, which rises from 0.85 at 13:00 to its maximum near
    14:00 and falls back by 14:20. Two narrow windows at 13:45 (amplitudes
    -1.50 and +1.44) shape it. Charging does not follow such a short spell:
    in the default ``ridecharge run`` (case 1, seed 0) the draw at the PV
    stations is about 420 kW at 13:00 and at 13:40 while the PV rises from
    815 to 974 kW, so most of the bump's energy counts as power loss.

    Examples
    --------
    >>> pv = paper_profile("cloudy_am")
    >>> pv.shape, float(pv.max())
    ((1440,), 1.0)
    """
    return _paper_profile_cached(_check_weather(weather))


@lru_cache(maxsize=len(WEATHERS))
def _paper_profile_cached(weather: str) -> np.ndarray:
    # read-only arrays, so sharing one per weather across calls is safe
    return PAPER_PROFILES[weather].profile()


def cloud_modulation(weather: str, hours: np.ndarray = _CLOCK_HOURS) -> np.ndarray:
    """The preset's cloud modulation of a weather scenario, relative to a sunny day.

    This is the factor :func:`pvlib_profile` applies to the clear-sky
    irradiance: 1 for ``"sunny"``; for a cloudy scenario, its preset
    modulation (:meth:`ParametricProfile.modulation`).

    Parameters
    ----------
    weather : {"sunny", "cloudy_am", "cloudy_pm"}
        Weather scenario.
    hours : array_like of float, default every minute of the day
        Clock times [h].

    Returns
    -------
    ndarray of float
        Non-negative factor, same shape as ``hours``.

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if ``weather`` is not in :data:`WEATHERS`.
    """
    hours = np.asarray(hours, dtype=float)
    if _check_weather(weather) == "sunny":
        return np.ones_like(hours)
    return PAPER_PROFILES[weather].modulation(hours)


_CLEARSKY_MODELS = ("ineichen", "haurwitz", "simplified_solis")


def pvlib_profile(
    latitude: float = 40.71,
    longitude: float = -74.01,
    date: str | _dt.date = "2022-03-01",
    weather: str = "sunny",
    tz: str = "America/New_York",
    *,
    model: str = "ineichen",
    altitude: float | None = None,
) -> np.ndarray:
    """Normalized clear-sky PV profile for a place and date, via pvlib.

    The global horizontal irradiance (GHI) of pvlib's clear-sky model at
    every local clock minute 00:00..23:59 of ``date``, times the preset's
    :func:`cloud_modulation` for ``weather``, normalized to peak 1. Runs
    offline: the Ineichen model's Linke turbidity and the site altitude are
    read from tables shipped with pvlib.

    Parameters
    ----------
    latitude, longitude : float, default New York City (40.71, -74.01)
        Site coordinates [deg].
    date : str or datetime.date, default "2022-03-01"
        Local calendar day (ISO ``YYYY-MM-DD``).
    weather : {"sunny", "cloudy_am", "cloudy_pm"}, default "sunny"
        Weather scenario.
    tz : str, default "America/New_York"
        IANA time zone of the local clock. On a daylight-saving change day
        the 1440 wall-clock minutes are kept (the skipped hour is shifted
        forward, the repeated hour is taken in standard time).
    model : {"ineichen", "haurwitz", "simplified_solis"}, default "ineichen"
        pvlib clear-sky model.
    altitude : float or None, default None
        Site altitude [m]; ``None`` looks it up in pvlib's table.

    Returns
    -------
    ndarray of float, shape (1440,)
        In [0, 1], peak 1.

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if a coordinate is out of range, the date or time zone cannot be
        parsed, ``weather`` or ``model`` is unknown, or the sun does not rise
        (polar night).
    """
    _check_weather(weather)
    if model not in _CLEARSKY_MODELS:
        raise InvalidInputError(f"model must be one of {list(_CLEARSKY_MODELS)}, got {model!r}.")
    if not (np.isfinite(latitude) and -90 <= latitude <= 90):
        raise InvalidInputError(f"latitude must be in [-90, 90] deg, got {latitude!r}.")
    if not (np.isfinite(longitude) and -180 <= longitude <= 180):
        raise InvalidInputError(f"longitude must be in [-180, 180] deg, got {longitude!r}.")
    try:
        day = pd.Timestamp(date).normalize()
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"date must be an ISO date like '2022-03-01', got {date!r}."
        ) from None
    if day.tzinfo is not None:
        raise InvalidInputError(
            f"date must be a calendar day without time zone, got {date!r}; use tz."
        )

    from pvlib.location import Location

    naive = pd.date_range(day, periods=MINUTES_PER_DAY, freq="min")
    try:
        times = naive.tz_localize(
            tz, nonexistent="shift_forward", ambiguous=np.zeros(MINUTES_PER_DAY, dtype=bool)
        )
    except (KeyError, ValueError, TypeError) as exc:  # zoneinfo/pytz: KeyError subclasses
        raise InvalidInputError(
            f"tz must be an IANA time zone like 'America/New_York', got {tz!r}."
        ) from exc
    site = Location(latitude, longitude, tz=tz, altitude=altitude)
    ghi = site.get_clearsky(times, model=model)["ghi"].to_numpy(dtype=float)
    ghi = np.nan_to_num(np.maximum(ghi, 0.0))
    if not ghi.max() > 0:
        raise InvalidInputError(
            f"no daylight at latitude={latitude}, longitude={longitude} on {day.date()}."
        )
    raw = (ghi / ghi.max()) * cloud_modulation(weather, _CLOCK_HOURS)
    return _normalize_peak(raw, f"pvlib_profile(weather={weather!r})")


def load_profile_csv(
    path: str | PathLike[str],
    column: str,
    *,
    normalize: bool = False,
) -> np.ndarray:
    """Read a normalized PV profile of one day from a CSV file.

    Parameters
    ----------
    path : str or path-like
        CSV file with a header row.
    column : str
        Name of the column holding the profile.
    normalize : bool, default False
        If False, values must already lie in [0, 1]. If True, negative
        values (sensor noise) are set to 0 and the profile is divided by its
        maximum, so the peak is 1.

    Returns
    -------
    ndarray of float, shape (1440,)
        Per-minute profile (index 0 = 00:00). A file with **1440 rows** is
        taken minute by minute; a file with **24 rows** holds hourly means,
        placed at the middle of each hour (hh:30) and linearly interpolated
        to every minute (held constant before 00:30 and after 23:30).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    InvalidInputError
        (a ``ValueError``) if ``column`` is missing (the message lists the columns), the row
        count is neither 1440 nor 24, a value is missing or not numeric,
        values fall outside [0, 1] with ``normalize=False``, or the profile
        is zero all day with ``normalize=True``.
    """
    frame = pd.read_csv(path)
    if column not in frame.columns:
        raise InvalidInputError(
            f"column {column!r} not found in {str(path)!r}; available columns: "
            f"{list(frame.columns)}."
        )
    values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise InvalidInputError(
            f"column {column!r} of {str(path)!r} has {bad.size} missing or non-numeric values "
            f"(first at data row {int(bad[0])}); fill them in."
        )
    if values.size == MINUTES_PER_DAY:
        profile = values
    elif values.size == 24:
        profile = np.interp(np.arange(MINUTES_PER_DAY), np.arange(24) * 60 + 30, values)
    else:
        raise InvalidInputError(
            f"column {column!r} of {str(path)!r} has {values.size} rows; expected 1440 "
            "(one per minute) or 24 (hourly)."
        )
    if normalize:
        return _normalize_peak(np.maximum(profile, 0.0), f"load_profile_csv({column!r})")
    low, high = float(profile.min()), float(profile.max())
    if low < 0 or high > 1:
        raise InvalidInputError(
            f"column {column!r} of {str(path)!r} has values in [{low:g}, {high:g}], outside "
            "[0, 1]; pass normalize=True to rescale it to peak 1."
        )
    profile = profile.copy()
    profile.setflags(write=False)
    return profile


def hourly_means(profile: np.ndarray) -> np.ndarray:
    """Mean of a per-minute profile over each clock hour, shape (24,).

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if ``profile`` does not have 1440 values.
    """
    profile = np.asarray(profile, dtype=float)
    if profile.shape != (MINUTES_PER_DAY,):
        raise InvalidInputError(f"profile must have shape (1440,), got {profile.shape}.")
    return profile.reshape(24, 60).mean(axis=1)


def daily_energy_hours(profile: np.ndarray) -> float:
    """Daily energy of a normalized profile in peak-hours [h].

    ``sum(profile) / 60``: the energy [kWh] a plant of 1 kW peak delivers.

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if ``profile`` does not have 1440 values.
    """
    return float(hourly_means(profile).sum())
