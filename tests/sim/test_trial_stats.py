"""The uncertainty ``evaluate`` reports beside its means (sim/trial_stats.py)."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.cli.evaluate import print_evaluation
from sim2real.sim.evaluate import evaluate_policy
from sim2real.sim.trial_stats import standard_error, wilson_interval


def test_wilson_interval_matches_the_textbook_values() -> None:
    # 10 of 20: 0.299 to 0.701; 0 of 20 still has an upper bound; 20 of 20 a lower one
    assert wilson_interval(10, 20) == pytest.approx((0.2993, 0.7007), abs=1e-4)
    assert wilson_interval(0, 20) == pytest.approx((0.0, 0.1611), abs=1e-4)
    assert wilson_interval(20, 20) == pytest.approx((0.8389, 1.0), abs=1e-4)
    low, high = wilson_interval(3, 20)
    assert low < 3 / 20 < high


def test_wilson_interval_refuses_impossible_counts() -> None:
    with pytest.raises(ValueError, match="5 successes in 4 trials"):
        wilson_interval(5, 4)
    with pytest.raises(ValueError):
        wilson_interval(0, 0)


def test_standard_error_of_a_mean() -> None:
    assert standard_error(np.array([1.0, 3.0])) == pytest.approx(1.0)
    assert standard_error(np.array([7.0])) == 0.0


def test_evaluate_reports_trials_up_and_its_interval(capsys) -> None:
    summary = evaluate_policy("cyclist", trials=3, seed=3, seconds=4.0, passive=True).summary()
    up = summary["trials"] - summary["falls"]  # a diverged trial counts as a fall too
    assert summary["trials_up"] == up
    low, high = summary["trials_up_interval"]
    assert (low, high) == pytest.approx(wilson_interval(up, 3))
    assert summary["distance_se_m"] == pytest.approx(standard_error(summary["distance_m"]))
    print_evaluation(summary, as_json=False)
    out = capsys.readouterr().out
    assert f"trials without a fall {up}/3 (95 % interval" in out
    assert "standard error" in out
