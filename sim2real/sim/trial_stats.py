"""How much a set of held-out trials says: the standard error of a mean and the Wilson
interval of a proportion.

A rider's trials are chaotic: on the snowboarder's bumps a change of 1e-12 in a weight
gives every ride another outcome (models/snowboarder/README.md), so a set of 20 is a
sample, and two policies, or two sets of layouts, differ by chance as well as by merit.
``evaluate`` reports these next to its means so that a reader can tell the two apart.
"""

from __future__ import annotations

import math

import numpy as np

#: the normal quantile of a two-sided 95 % interval
Z_95 = 1.959963984540054


def standard_error(values: np.ndarray) -> float:
    """The standard error of the mean of ``values`` (their units): the sample standard
    deviation over sqrt(n); 0 for fewer than two values."""
    values = np.asarray(values, dtype=np.float64)
    if values.size < 2:
        return 0.0
    return float(np.std(values, ddof=1) / math.sqrt(values.size))


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval (fractions in [0, 1]) of ``successes`` in ``trials``:
    unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n.

    Raises:
        ValueError: ``trials`` < 1 or ``successes`` outside [0, trials].
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"{successes} successes in {trials} trials: need 0 <= k <= n, n >= 1")
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)
