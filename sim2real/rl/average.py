"""The running mean of a PPO run's networks over its checkpoints (weight averaging).

A PPO run at its plateau wanders: from one checkpoint to the next its validation count
moves by more than its standard error while the network stays in one basin. The mean of
the networks of several checkpoints (the idea of Izmailov et al. 2018, "Averaging weights
leads to wider optima") rides with less of that wander. ``WeightMean`` keeps the sum of
each layer's weights and biases, added in checkpoint order, and their count; the mean is
the sum over the count, so the same checkpoints give the same mean, bit for bit, whether
the run was stopped and resumed or not (the sums travel in its checkpoint).
"""

from __future__ import annotations

import numpy as np

Layers = list[tuple[np.ndarray, np.ndarray]]

PREFIX = "mean_sum"


class WeightMean:
    """The sum of the networks added, and the iterations they are of; ``mean()`` their
    mean, layer by layer."""

    def __init__(self) -> None:
        self.sums: list[np.ndarray] = []
        self.iterations: list[int] = []

    @property
    def count(self) -> int:
        """How many networks the mean is of."""
        return len(self.iterations)

    def add(self, layers: Layers, iteration: int) -> None:
        """Add the (W, b) layers of the network after ``iteration`` iterations (copied:
        the actor goes on moving)."""
        arrays = [a for layer in layers for a in layer]
        if not self.sums:
            self.sums = [np.array(a, dtype=np.float64) for a in arrays]
        else:
            for total, a in zip(self.sums, arrays, strict=True):
                total += a
        self.iterations.append(int(iteration))

    def mean(self) -> Layers:
        """The mean network's (W, b) layers.

        Raises:
            ValueError: nothing was added yet.
        """
        if self.count == 0:
            raise ValueError("no network added to the mean yet")
        arrays = [total / self.count for total in self.sums]
        return [(arrays[i], arrays[i + 1]) for i in range(0, len(arrays), 2)]

    def arrays(self) -> dict[str, np.ndarray]:
        """The sums and iterations by name, for the run's checkpoint NPZ."""
        out = {f"{PREFIX}{i}": total for i, total in enumerate(self.sums)}
        out[f"{PREFIX}_iterations"] = np.array(self.iterations, dtype=np.int64)
        return out

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore what ``arrays`` returned (absent keys: an empty mean)."""
        self.iterations = [int(i) for i in arrays.get(f"{PREFIX}_iterations", [])]
        n = sum(1 for k in arrays if k.startswith(PREFIX) and k[len(PREFIX) :].isdigit())
        self.sums = [np.array(arrays[f"{PREFIX}{i}"], dtype=np.float64) for i in range(n)]
