"""Confidence intervals over Monte Carlo seeds: one Student-t helper for every table and figure.

The tables (:mod:`ridecharge.analysis.table`), the figures (:mod:`ridecharge.analysis.figures`) and
the demand calibration (:mod:`ridecharge.analysis.calibrate_demand`) all report a mean
over independent seeds with the two-sided Student-t interval

.. math::

    \\bar x \\pm t_{(1+c)/2,\\, n-1} \\, s / \\sqrt{n},

computed here (on :data:`scipy.stats.t`). Two rules apply everywhere:

- **Physical range.** A quantity with a physical range (a QoS or a PL in
  [0, 100] %, a number of EVs in [0, fleet size], a power >= 0) gets its
  interval *clipped* to that range: ``low``/``high`` never leave it, and
  :attr:`MeanCI.clipped` says when the clipping changed them. The
  half-width stays the t half-width (what the ``mean +- half`` cells print).
- **Few seeds.** Below :data:`MIN_SEEDS` seeds a t-interval says little (with
  2 seeds ``t`` is 12.7): :func:`mean_ci` then emits a
  :class:`FewSeedsWarning` naming the quantity and the number of seeds.
"""

from __future__ import annotations

import contextlib
import math
import sys
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TextIO

import numpy as np
from scipy import stats

__all__ = [
    "MIN_SEEDS",
    "FewSeedsWarning",
    "MeanCI",
    "clip_interval",
    "few_seeds_as_messages",
    "format_interval",
    "mean_ci",
    "t_half_width",
    "warn_few_seeds",
]

#: Fewest seeds for which the intervals are reported without a warning.
MIN_SEEDS = 5


class FewSeedsWarning(UserWarning):
    """An interval was computed from fewer than :data:`MIN_SEEDS` seeds."""


@dataclass(frozen=True)
class MeanCI:
    """Sample mean with a two-sided Student-t confidence interval.

    Attributes
    ----------
    mean : float
        Sample mean.
    half_width : float
        ``t_{(1+c)/2, n-1} * s / sqrt(n)`` (nan for n < 2), not clipped.
    low, high : float
        ``mean -+ half_width``, clipped to ``bounds`` when given.
    n : int
        Number of finite values used.
    std : float
        Sample standard deviation (ddof = 1; nan for n < 2).
    confidence : float
        Confidence level ``c``.
    clipped : bool
        Whether the bounds moved ``low`` or ``high``.
    """

    mean: float
    half_width: float
    low: float
    high: float
    n: int
    std: float
    confidence: float
    clipped: bool = False


def _check_confidence(confidence: float) -> float:
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"confidence = {confidence!r} is invalid: a level in (0, 1), e.g. 0.95.")
    return float(confidence)


def _check_bounds(bounds: tuple[float, float] | None) -> tuple[float, float] | None:
    if bounds is None:
        return None
    lo, hi = (float(b) for b in bounds)
    if math.isnan(lo) or math.isnan(hi) or lo > hi:
        raise ValueError(f"bounds = {bounds!r} is invalid: give (low, high) with low <= high "
                         "(use -inf / inf for no bound).")
    return lo, hi


def t_half_width(std: np.ndarray | float, n: np.ndarray | int,
                 confidence: float = 0.95) -> np.ndarray:
    """Student-t half-width ``t_{(1+c)/2, n-1} * std / sqrt(n)``, elementwise.

    Parameters
    ----------
    std : array_like
        Sample standard deviations (ddof = 1), in the units of the data.
    n : array_like of int
        Sample sizes (broadcast against ``std``).
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    ndarray
        Half-widths, in the units of ``std``; nan where ``n < 2``.

    Raises
    ------
    ValueError
        If ``confidence`` is not in (0, 1).

    Examples
    --------
    >>> round(float(t_half_width(1.0, 3)), 4)
    2.4841
    """
    level = _check_confidence(confidence)
    s = np.asarray(std, dtype=float)
    size = np.asarray(n, dtype=float)
    enough = size >= 2
    df = np.where(enough, size - 1.0, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        half = stats.t.ppf(0.5 + 0.5 * level, df) * s / np.sqrt(np.where(enough, size, 1.0))
    return np.where(enough, half, np.nan)


def clip_interval(low: np.ndarray | float, high: np.ndarray | float,
                  bounds: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """Clip an interval (elementwise) to a physical range; nan stays nan.

    Parameters
    ----------
    low, high : array_like
        Interval ends.
    bounds : (float, float) or None
        ``(lowest, highest)`` physical values; None leaves the interval as is.

    Returns
    -------
    (ndarray, ndarray)
        The clipped ends.

    Raises
    ------
    ValueError
        If ``bounds`` is not an ordered pair.
    """
    lo_hi = _check_bounds(bounds)
    low_a, high_a = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if lo_hi is None:
        return low_a, high_a
    # np.clip keeps nan (an interval that does not exist stays absent)
    return np.clip(low_a, *lo_hi), np.clip(high_a, *lo_hi)


def warn_few_seeds(n: int, what: str = "values", *, min_seeds: int = MIN_SEEDS,
                   stacklevel: int = 2) -> None:
    """Warn (:class:`FewSeedsWarning`) when ``0 < n < min_seeds``.

    Parameters
    ----------
    n : int
        Seeds behind an interval.
    what : str
        The quantity, named in the message.
    min_seeds : int
        Fewest seeds without a warning.
    stacklevel : int
        As in :func:`warnings.warn`, counted from the caller.

    Raises
    ------
    None
    """
    if 0 < n < min_seeds:
        warnings.warn(f"{what}: a Student-t interval from {n} seed(s) says little (fewer than "
                      f"{min_seeds}); run more seeds (--seeds {min_seeds} or more).",
                      FewSeedsWarning, stacklevel=stacklevel + 1)


def mean_ci(values: Iterable[float], confidence: float = 0.95, *,
            bounds: tuple[float, float] | None = None, what: str = "values",
            min_seeds: int = MIN_SEEDS) -> MeanCI:
    """Mean and Student-t confidence interval of independent samples (one per seed).

    Parameters
    ----------
    values : iterable of float
        Samples; non-finite values are left out.
    confidence : float
        Two-sided confidence level in (0, 1).
    bounds : (float, float), optional
        Physical range of the quantity (e.g. ``(0, 100)`` for a QoS in %):
        ``low`` and ``high`` are clipped to it.
    what : str
        Name of the quantity in the few-seeds warning.
    min_seeds : int
        Fewer finite samples (but at least one) emit a :class:`FewSeedsWarning`.

    Returns
    -------
    MeanCI
        ``n = 0`` gives nan everywhere; ``n = 1`` a nan half-width.

    Raises
    ------
    ValueError
        If ``confidence`` is not in (0, 1) or ``bounds`` is not ordered.

    Examples
    --------
    >>> ci = mean_ci([1.0, 2.0, 3.0], min_seeds=1)
    >>> ci.mean, round(ci.half_width, 4)
    (2.0, 2.4841)
    >>> mean_ci([99.0, 100.0, 100.0], bounds=(0, 100), min_seeds=1).high
    100.0
    """
    level = _check_confidence(confidence)
    lo_hi = _check_bounds(bounds)
    x = np.asarray(list(values), dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    warn_few_seeds(n, what, min_seeds=min_seeds)
    if n == 0:
        return MeanCI(math.nan, math.nan, math.nan, math.nan, 0, math.nan, level)
    mean = float(x.mean())
    if n == 1:
        return MeanCI(mean, math.nan, math.nan, math.nan, 1, math.nan, level)
    std = float(x.std(ddof=1))
    half = float(t_half_width(std, n, level))
    low, high = clip_interval(mean - half, mean + half, lo_hi)
    clipped = bool(low != mean - half or high != mean + half)
    return MeanCI(mean, half, float(low), float(high), n, std, level, clipped)


def format_interval(mean: float, half_width: float, digits: int = 2, *, scale: float = 1.0,
                    missing: str = "not run") -> str:
    """A table cell ``mean ± half-width``, as every Markdown table of the experiments prints it.

    Parameters
    ----------
    mean, half_width : float
        From :class:`MeanCI` (in the quantity's unit).
    digits : int
        Decimals of both numbers.
    scale : float
        Factor applied to both first (``100`` prints a fraction in %).
    missing : str
        The cell when ``mean`` is not finite (no finished run).

    Returns
    -------
    str
        ``missing``; the mean alone when the half-width is not finite (one
        seed); else ``"<mean> ± <half>"``.

    Examples
    --------
    >>> format_interval(0.9512, 0.0123, 1, scale=100)
    '95.1 ± 1.2'
    """
    if not math.isfinite(mean):
        return missing
    if not math.isfinite(half_width):
        return f"{scale * mean:.{digits}f}"
    return f"{scale * mean:.{digits}f} ± {scale * half_width:.{digits}f}"


@contextlib.contextmanager
def few_seeds_as_messages(command: str, stream: TextIO | None = None) -> Iterator[None]:
    """Inside a command, print each :class:`FewSeedsWarning` once as a one-line message.

    The warning then reads like the command's other messages
    (``ridecharge table: warning: ...``) instead of a Python warning with a
    file name and a source line.

    Parameters
    ----------
    command : str
        Name in the message, e.g. ``"ridecharge table"``.
    stream : file, optional
        Where to print (default ``sys.stderr``).

    Raises
    ------
    None
    """
    seen: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FewSeedsWarning)
        try:
            yield
        finally:
            others = []
            for item in caught:
                if issubclass(item.category, FewSeedsWarning):
                    text = str(item.message)
                    if text not in seen:
                        seen.append(text)
                else:
                    others.append(item)
    for item in others:  # not ours: hand them back to the normal machinery
        warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    for text in seen:
        print(f"{command}: warning: {text}", file=stream or sys.stderr)
