"""Fit the paper-preset PV profiles of :mod:`ridecharge.pv` to the authors' curves.

Usage::

    python -m ridecharge.analysis.fit_pv PATH/TO/PV_norm.csv [--table]

``PV_norm.csv`` is the authors' file of normalized per-minute PV output
(1440 rows; columns ``Sunny``, ``Cloud am``, ``Cloud pm``, each peaking at
1). The file is read only when this script runs; the package embeds the
parameters it prints (``ridecharge/pv.py``: ``_PAPER_BELL`` and
``_PAPER_WINDOWS``).

Model (:class:`ridecharge.pv.ParametricProfile`): a bell
``sin(pi * clip((t - t_r) / (t_s - t_r), 0, 1)) ** k`` times
``max(0, 1 + sum_j a_j exp(-(t - c_j)^2 / (2 s_j^2)))``, normalized to peak 1.

Procedure (deterministic):

1. Sunny: fit ``t_r, t_s, k`` and :data:`SUNNY_WINDOWS` windows, added one
   at a time at the hour with the largest hourly-mean residual, refitting
   all parameters after each addition.
2. Cloudy morning / afternoon: keep the sunny bell and fit
   :data:`CLOUDY_WINDOWS` windows the same way, so each cloudy preset is the
   sunny bell times a cloud modulation (reused by ``pvlib_profile``).

Each fit is a :func:`scipy.optimize.least_squares` on the stacked residuals
``[per-minute error, 5 x hourly-mean error, 20 x relative daily-energy error]``.
``--table`` also prints the CSV's hourly means and daily energies that the
tests embed.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from ridecharge.pv import ParametricProfile, Window, daily_energy_hours, hourly_means

#: CSV column of each weather scenario.
COLUMNS = {"sunny": "Sunny", "cloudy_am": "Cloud am", "cloudy_pm": "Cloud pm"}
SUNNY_WINDOWS = 4
CLOUDY_WINDOWS = 6
HOURLY_WEIGHT = 5.0
ENERGY_WEIGHT = 20.0
# Parameter boxes: amplitude [-], centre [h], width [h]; bell sunrise/sunset [h], exponent.
WINDOW_LOWER = (-1.5, 5.0, 0.1)
WINDOW_UPPER = (1.5, 21.0, 4.0)
BELL_START = (6.5, 19.2, 1.0)
BELL_LOWER = (4.0, 16.0, 0.3)
BELL_UPPER = (9.0, 22.0, 4.0)


def _profile(bell: Sequence[float] | np.ndarray, windows: np.ndarray) -> np.ndarray:
    sunrise, sunset, exponent = (float(v) for v in bell)
    spec = ParametricProfile(sunrise, sunset, exponent,
                             windows=tuple(Window(*w) for w in np.reshape(windows, (-1, 3))))
    return spec.bell() * spec.modulation()


def _normalized(bell: Sequence[float] | np.ndarray, windows: np.ndarray) -> np.ndarray:
    raw = _profile(bell, windows)
    return raw / raw.max()


def _residuals(profile: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.concatenate(
        [
            profile - target,
            HOURLY_WEIGHT * (hourly_means(profile) - hourly_means(target)),
            [ENERGY_WEIGHT * (profile.sum() / target.sum() - 1.0)],
        ]
    )


def fit_curve(
    target: np.ndarray, n_windows: int, bell: Sequence[float] | None = None
) -> tuple[tuple[float, float, float], np.ndarray]:
    """Fit one curve; ``bell=None`` fits the bell too, else keeps it fixed.

    Returns the bell ``(t_r, t_s, k)`` and the windows as an ``(n, 3)`` array.
    """
    fit_bell = bell is None
    bell_now = np.array(BELL_START if fit_bell else bell, dtype=float)
    windows = np.zeros((0, 3))
    for _ in range(n_windows):
        gap = hourly_means(target) - hourly_means(_normalized(bell_now, windows))
        gap[:5] = 0.0  # no windows in the dark hours
        gap[21:] = 0.0
        hour = int(np.argmax(np.abs(gap)))
        start = [np.clip(2 * gap[hour], -0.9, 0.9), hour + 0.5, 0.7]
        windows = np.vstack([windows, start])
        n = windows.shape[0]
        lower = np.array(WINDOW_LOWER * n)
        upper = np.array(WINDOW_UPPER * n)
        if fit_bell:
            lower = np.r_[BELL_LOWER, lower]
            upper = np.r_[BELL_UPPER, upper]
            x0 = np.r_[bell_now, windows.ravel()]
        else:
            x0 = windows.ravel()
        x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)

        def fun(x: np.ndarray, fixed: np.ndarray = bell_now) -> np.ndarray:
            b, w = (x[:3], x[3:]) if fit_bell else (fixed, x)
            return _residuals(_normalized(b, w), target)

        x = least_squares(fun, x0, bounds=(lower, upper), x_scale="jac").x
        if fit_bell:
            bell_now, windows = x[:3], x[3:].reshape(-1, 3)
        else:
            windows = x.reshape(-1, 3)
    return (float(bell_now[0]), float(bell_now[1]), float(bell_now[2])), windows


def scores(profile: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """Relative daily-energy error and correlation of the 24 hourly means."""
    energy = daily_energy_hours(profile) / daily_energy_hours(target) - 1.0
    corr = float(np.corrcoef(hourly_means(profile), hourly_means(target))[0, 1])
    return energy, corr


def main(argv: Sequence[str] | None = None) -> int:
    """Fit all three curves and print the constants for ``ridecharge/pv.py``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", help="path to the authors' PV_norm.csv")
    parser.add_argument("--table", action="store_true", help="print hourly means and energies")
    args = parser.parse_args(argv)

    data = pd.read_csv(args.csv)
    missing = [c for c in COLUMNS.values() if c not in data.columns]
    if missing or len(data) != 1440:
        parser.error(f"{args.csv}: need 1440 rows and columns {list(COLUMNS.values())}")
    targets = {w: data[c].to_numpy(dtype=float) for w, c in COLUMNS.items()}

    bell, sunny_windows = fit_curve(targets["sunny"], SUNNY_WINDOWS)
    fitted = {"sunny": sunny_windows}
    for weather in ("cloudy_am", "cloudy_pm"):
        fitted[weather] = fit_curve(targets[weather], CLOUDY_WINDOWS, bell=bell)[1]

    rounded_bell = tuple(round(v, 4) for v in bell)
    print(
        "_PAPER_BELL = {"
        + ", ".join(
            f'"{k}": {v:.4f}'
            for k, v in zip(("sunrise_hour", "sunset_hour", "exponent"), rounded_bell, strict=True)
        )
        + "}"
    )
    print("_PAPER_WINDOWS = {")
    for weather, windows in fitted.items():
        print(f'    "{weather}": (')
        for a, c, s in np.round(windows, 4):
            print(f"        ({a:.4f}, {c:.4f}, {s:.4f}),")
        print("    ),")
    print("}")
    for weather, windows in fitted.items():
        profile = _normalized(rounded_bell, np.round(windows, 4))
        energy, corr = scores(profile, targets[weather])
        print(f"# {weather}: daily energy error {100 * energy:+.3f} %, hourly corr {corr:.5f}")
    if args.table:
        print("HOURLY_MEANS = {")
        for weather, target in targets.items():
            values = ", ".join(f"{v:.4f}" for v in hourly_means(target))
            print(f'    "{weather}": ({values}),')
        print("}")
        print(
            "DAILY_ENERGY_HOURS = {"
            + ", ".join(f'"{w}": {daily_energy_hours(t):.5f}' for w, t in targets.items())
            + "}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
