"""Measured against simulated joint angles, one panel per joint (``sim2real compare``)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np


def plot_compare(
    t: np.ndarray,
    joint_names: tuple[str, ...],
    measured: np.ndarray,
    simulated: Mapping[str, np.ndarray],
    png_path: Path,
    title: str,
    seconds: float | None = 4.0,
) -> None:
    """Draw ``measured`` (T, J) [rad] and each ``simulated`` (T, J) [rad] against ``t`` [s].

    Angles are drawn in degrees over the first ``seconds`` of the run (None: all of
    it); each simulated curve's label carries its RMSE on that joint over the whole
    run. The PNG is written atomically.
    """
    shown = slice(None) if seconds is None else t <= t[0] + seconds
    n = len(joint_names)
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.4 * rows), sharex=True)
    axes = np.atleast_1d(axes).ravel()
    styles = ["tab:red", "tab:green", "tab:purple", "tab:orange"]
    for j, name in enumerate(joint_names):
        ax = axes[j]
        ax.plot(t[shown], np.degrees(measured[shown, j]), color="k", lw=1.4, label="measured")
        for (label, q), color in zip(simulated.items(), styles, strict=False):
            rmse = math.degrees(float(np.sqrt(np.mean((q[:, j] - measured[:, j]) ** 2))))
            ax.plot(
                t[shown],
                np.degrees(q[shown, j]),
                color=color,
                lw=0.9,
                label=f"{label} ({rmse:.2f}°)",
            )
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, loc="upper right")
    for ax in axes[n:]:
        ax.axis("off")
    for ax in axes[(rows - 1) * cols : n]:
        ax.set_xlabel("time [s]", fontsize=8)
    fig.supylabel("joint angle [deg]", fontsize=9)
    span = "" if seconds is None else f"; first {seconds:g} s shown, RMSE over the whole run"
    fig.suptitle(title + span, fontsize=10)
    fig.tight_layout()
    partial = png_path.with_name(png_path.name + ".partial.png")
    fig.savefig(partial, dpi=90)
    plt.close(fig)
    partial.replace(png_path)
