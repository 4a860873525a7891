"""ppo.png: a ``sim2real ppo`` run's validation and training figures against iteration."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from sim2real.viz.plots import read_csv_columns


def plot_ppo(csv_path: Path, png_path: Path) -> None:
    """Validation distance [m] and rides without a fall against iteration, with the
    training episodes' path and share up beside them."""
    data = read_csv_columns(csv_path, "a `sim2real ppo` run")
    it = data["iteration"]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6), dpi=110, sharex=True)
    top.plot(it, data["validation_distance_m"], "o-", color="tab:blue", label="validation")
    averaged = "mean_validation_up" in data and not np.all(np.isnan(data["mean_validation_up"]))
    if averaged:
        top.plot(
            it,
            data["mean_validation_distance_m"],
            "s-",
            color="tab:purple",
            ms=3,
            label="validation, mean of checkpoints (policy_mean.json)",
        )
    top.plot(it, data["path_m"], ".--", color="0.5", label="training (sampled actions)")
    top.set_ylabel("mean distance [m]")
    top.legend(loc="best", fontsize=8)
    top.grid(alpha=0.3)
    up = data["validation_up"] / data["validation_trials"]
    bottom.plot(it, 100 * up, "o-", color="tab:green", label="validation")
    if averaged:
        mean_up = data["mean_validation_up"] / data["validation_trials"]
        bottom.plot(
            it,
            100 * mean_up,
            "s-",
            color="tab:purple",
            ms=3,
            label="validation, mean of checkpoints",
        )
    bottom.plot(it, 100 * (1 - data["fell"]), ".--", color="0.5", label="training")
    bottom.set_ylabel("rides without a fall [%]")
    bottom.set_xlabel("iteration")
    bottom.legend(loc="best", fontsize=8)
    bottom.grid(alpha=0.3)
    trials = int(data["validation_trials"][-1])
    top.set_title(
        f"{Path(csv_path).parent.name}: validation on {trials} layouts, "
        f"{int(data['validation_up'][-1])} without a fall at iteration {int(it[-1])}"
    )
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
