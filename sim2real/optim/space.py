"""The declared, bounded parameter space an optimizer searches (bam's ``Parameter``, flat)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ParameterSpace:
    """A flat parameter vector, declared group by group.

    Attributes:
        names: one name per parameter, e.g. ``amplitude[L1_yaw][1]``.
        groups: the group of each parameter (``offset``, ``amplitude``, ...); the
            annealer's step constant k is set per group.
        lower, upper: bounds of each parameter.
        periodic: parameters that wrap around [lower, upper) instead of clipping
            (phases).
    """

    names: tuple[str, ...]
    groups: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    periodic: np.ndarray

    @property
    def size(self) -> int:
        return len(self.names)

    def project(self, params: np.ndarray) -> np.ndarray:
        """Wrap periodic parameters and clip the others into their bounds."""
        params = np.asarray(params, dtype=np.float64)
        span = self.upper - self.lower
        wrapped = self.lower + np.mod(params - self.lower, span)
        clipped = np.clip(params, self.lower, self.upper)
        return np.where(self.periodic, wrapped, clipped)
