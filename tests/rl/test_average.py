"""rl/average.py: the running mean of a run's networks and its round trip."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.rl.average import WeightMean


def _net(value: float) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.full((3, 2), value), np.full(3, -value)), (np.full((1, 3), 2 * value), np.zeros(1))]


def test_the_mean_is_layer_by_layer_and_survives_a_checkpoint_round_trip() -> None:
    mean = WeightMean()
    with pytest.raises(ValueError, match="no network"):
        mean.mean()
    first = _net(0.25)
    mean.add(first, 100)
    first[0][0][...] = 9.0  # the actor moves on: the mean holds its own copy
    mean.add(_net(0.5), 125)
    (w1, b1), (w2, b2) = mean.mean()
    np.testing.assert_array_equal(w1, np.full((3, 2), 0.375))
    np.testing.assert_array_equal(b1, np.full(3, -0.375))
    np.testing.assert_array_equal(w2, np.full((1, 3), 0.75))
    np.testing.assert_array_equal(b2, np.zeros(1))
    again = WeightMean()
    again.load_arrays(mean.arrays())
    assert again.iterations == [100, 125] and again.count == 2
    for a, b in zip(again.mean(), mean.mean(), strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
    empty = WeightMean()
    empty.load_arrays({"log_std": np.zeros(6)})  # a checkpoint of a run without a mean
    assert empty.count == 0 and empty.sums == []
