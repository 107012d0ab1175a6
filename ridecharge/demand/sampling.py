"""Sub-sampling a day of trips: the unbiased per-trip draw and the authors' rounding.

The paper keeps 1/8 of the TLC trips so that the day fits its 100-EV fleet.
:func:`subsample` draws the kept requests with one of the two rules of
:data:`SAMPLING_METHODS`; :func:`ridecharge.demand.load_tlc_parquet` calls
it on the trips it kept after the window and zone filters.
"""

from __future__ import annotations

import numpy as np

from gnep.exceptions import InvalidInputError

__all__ = ["SAMPLING_METHODS", "subsample"]

#: Sub-sampling rules of :func:`ridecharge.demand.load_tlc_parquet` (:func:`subsample`): an unbiased per-trip
#: Bernoulli draw (default) and the authors' per-minute rounding.
SAMPLING_METHODS: tuple[str, ...] = ("bernoulli", "paper-rounding")


def subsample(
    minutes: np.ndarray,
    fraction: float,
    rng: np.random.Generator | int | None,
    sampling: str = "bernoulli",
) -> np.ndarray:
    """Positions of the requests kept by sub-sampling, in increasing order.

    * ``"bernoulli"`` keeps each request independently with probability
      ``fraction`` (one uniform draw per request, in the given order): the
      expected count of every minute is exactly ``fraction`` times its
      requests.
    * ``"paper-rounding"`` (the authors' rule) keeps, in each minute with
      ``n`` requests, ``round(n * fraction)`` of them (numpy rounding, halves
      to even) drawn without replacement; biased where minutes have few
      requests (with 1/8, a minute of 1-4 requests keeps none).

    Parameters
    ----------
    minutes : ndarray of int, shape (n,)
        Request minutes [min], sorted (non-decreasing).
    fraction : float
        Share kept, in (0, 1]; 1 keeps every request without a draw.
    rng : numpy.random.Generator or int or None
        Random generator (or seed); required when ``fraction < 1``.
    sampling : {"bernoulli", "paper-rounding"}, default "bernoulli"
        Rule, see above.

    Returns
    -------
    ndarray of int64
        Indices into ``minutes`` of the kept requests.

    Raises
    ------
    InvalidInputError
        If ``sampling`` is unknown, ``fraction`` is outside (0, 1] or ``rng``
        is missing while sub-sampling.

    Examples
    --------
    >>> minutes = np.array([0, 0, 0, 0, 0, 0, 0, 0, 5, 5])
    >>> subsample(minutes, 0.5, rng=1, sampling="paper-rounding").size  # 4 + 1
    5
    """
    _check_method(sampling)
    fraction = _check_fraction(fraction, rng)
    if fraction < 1 and sampling == "bernoulli":
        return np.flatnonzero(np.random.default_rng(rng).random(minutes.size) < fraction)
    if fraction < 1:
        gen = np.random.default_rng(rng)
        _, first, counts = np.unique(minutes, return_index=True, return_counts=True)
        keep_parts = []
        for lo, n in zip(first.tolist(), counts.tolist(), strict=True):
            k = int(np.round(n * fraction))
            if k:
                keep_parts.append(lo + np.sort(gen.choice(n, size=k, replace=False)))
        return np.concatenate(keep_parts) if keep_parts else np.zeros(0, dtype=np.int64)
    return np.arange(minutes.size)


def _check_method(sampling: str) -> None:
    if sampling not in SAMPLING_METHODS:
        raise InvalidInputError(
            f"sampling must be one of {SAMPLING_METHODS}, got {sampling!r}."
        )


def _check_fraction(sample_fraction: float, rng: object) -> float:
    fraction = float(sample_fraction)
    if not (0 < fraction <= 1):
        raise InvalidInputError(f"sample_fraction must be in (0, 1], got {sample_fraction!r}.")
    if fraction < 1 and rng is None:
        raise InvalidInputError(
            "rng is required when sample_fraction < 1: pass a numpy Generator or an int seed."
        )
    return fraction
