"""anneal.png: fitness and temperature against iteration, like the paper's Figure 3."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from sim2real.errors import ConfigError
from sim2real.tasks.base import DIVERGED_FITNESS


def read_csv_columns(path: Path, what: str = "a run directory") -> dict[str, np.ndarray]:
    """Columns of a run's CSV log as float arrays (an empty cell is NaN); ``what`` the
    folder should be, for the error when the file is missing."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: no {path.name} here; is this {what}?") from exc
    if not rows:
        raise ConfigError(f"{path}: {path.name} has no rows yet")
    return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}


def read_anneal_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of an anneal.csv as float arrays."""
    return read_csv_columns(path)


def plot_anneal(csv_path: Path, png_path: Path, title: str | None = None) -> None:
    """Draw fitness (current, best, candidates) and temperature T against iteration."""
    data = read_anneal_csv(csv_path)
    it = data["iteration"]
    candidate = np.where(
        data["candidate_fitness"] <= DIVERGED_FITNESS, np.nan, data["candidate_fitness"]
    )
    fig, ax = plt.subplots(figsize=(9, 4.8), dpi=110)
    ax.plot(it, candidate, ".", ms=1.5, color="0.75", label="candidate", rasterized=True)
    ax.plot(it, data["fitness"], lw=1.0, color="tab:blue", label="fitness (current)")
    ax.plot(it, data["best_fitness"], lw=1.5, color="tab:green", label="best fitness")
    ax.set_xlabel("iteration")
    ax.set_ylabel("fitness")
    ax.grid(alpha=0.3)
    finite = candidate[np.isfinite(candidate)]
    if finite.size:
        low = np.percentile(finite, 1)
        high = np.nanmax(data["best_fitness"])
        pad = 0.05 * max(high - low, 1e-6)
        ax.set_ylim(low - pad, high + pad)
    twin = ax.twinx()
    twin.plot(it, data["temperature"], lw=1.2, color="tab:red", label="temperature")
    twin.set_ylabel("temperature T", color="tab:red")
    twin.tick_params(axis="y", colors="tab:red")
    lines = ax.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], loc="lower right", fontsize=8)
    accepted = data["accepted"][1:].mean() if len(it) > 1 else 1.0
    ax.set_title(
        title
        or f"{Path(csv_path).parent.name}: best {data['best_fitness'][-1]:.3f} after "
        f"{int(it[-1])} iterations, {100 * accepted:.0f}% accepted"
    )
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
