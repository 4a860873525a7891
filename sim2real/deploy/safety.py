"""Where targets are made safe, in one place: non-finite -> hold, clamp, step cap.

Every target the deploy loop sends passes ``SafetyFilter.apply``:

1. a NaN or inf target holds that joint's last safe target;
2. targets are clamped to the rig's joint limits;
3. no target moves more than ``max_step`` [rad] from the last one (a speed cap of
   ``max_speed * control_dt``).

The counts of each intervention are kept for the run's summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SafetyFilter:
    """Per-joint safety for one control loop.

    Attributes:
        lower, upper: joint limits [rad], in the loop's joint order.
        max_step: the most a target may move per cycle [rad].
        last: the last safe targets [rad] (start: the present pose).
    """

    lower: np.ndarray
    upper: np.ndarray
    max_step: float
    last: np.ndarray
    counts: dict[str, int] = field(
        default_factory=lambda: {"non_finite": 0, "clamped": 0, "rate_limited": 0}
    )

    def apply(self, raw: np.ndarray) -> np.ndarray:
        """The safe version of ``raw`` targets [rad]; updates ``last``."""
        raw = np.asarray(raw, dtype=np.float64)
        finite = np.isfinite(raw)
        self.counts["non_finite"] += int(np.sum(~finite))
        target = np.where(finite, raw, self.last)
        clamped = np.clip(target, self.lower, self.upper)
        self.counts["clamped"] += int(np.sum(clamped != target))
        step = np.clip(clamped - self.last, -self.max_step, self.max_step)
        self.counts["rate_limited"] += int(np.sum(step != clamped - self.last))
        self.last = np.clip(self.last + step, self.lower, self.upper)
        return self.last.copy()


def ramp(start: np.ndarray, goal: np.ndarray, max_step: float) -> list[np.ndarray]:
    """Poses from ``start`` to ``goal`` [rad], no joint moving more than ``max_step`` each."""
    distance = float(np.max(np.abs(goal - start))) if len(start) else 0.0
    steps = max(1, int(np.ceil(distance / max_step)))
    return [start + (goal - start) * (i / steps) for i in range(1, steps + 1)]
