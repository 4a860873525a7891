"""Simulated annealing whose step sizes adapt per parameter group (after Corana et al. 1987).

The paper's annealer (annealer.py) moves a parameter of group g by ``r k_g (T + 1)``
with fixed step constants k_g: too large late in a run (most moves are rejected), or
too small early on. ``AdaptiveAnnealer`` keeps everything else of the paper's chain —
the moves, the Metropolis rule, the schedule, one random stream per iteration — and
scales each group's k_g by a factor that holds the group's acceptance near ``target``:
every ``window`` iterations, for each group whose parameters were moved, with
acceptance a (accepted moves over moves of that group in the window)::

    factor_g <- factor_g * exp(gain * (a - target))        clipped to [min_factor, max_factor]

Corana et al. ("Minimizing multimodal functions of continuous variables with the
simulated annealing algorithm", ACM TOMS 13(3), 1987) adapt each variable's step to hold
acceptance between 0.4 and 0.6; the target here is lower by default, as a chain that moves
M of n parameters at once wants smaller steps. The factors are part of the state
(checkpoints), and the run still depends only on the seed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from sim2real.optim.annealer import Annealer, LogRow
from sim2real.optim.schedule import Schedule
from sim2real.optim.space import ParameterSpace


@dataclass(frozen=True)
class StepAdaptation:
    """How the step factors adapt.

    Attributes:
        target: the acceptance each group's factor steers towards.
        window: iterations between two updates.
        gain: the update's gain (ln-factor change per unit of acceptance error).
        min_factor, max_factor: bounds of each group's factor on its k.
    """

    target: float = 0.25
    window: int = 25
    gain: float = 2.0
    min_factor: float = 0.02
    max_factor: float = 5.0

    def __post_init__(self) -> None:
        if not 0.0 < self.target < 1.0:
            raise ValueError(f"target acceptance {self.target} must be in (0, 1)")
        if self.window < 1 or self.gain <= 0.0:
            raise ValueError("window must be >= 1 and gain > 0")
        if not 0.0 < self.min_factor <= 1.0 <= self.max_factor:
            raise ValueError("need 0 < min_factor <= 1 <= max_factor")


class AdaptiveAnnealer(Annealer):
    """The paper's chain with step factors per group (module docstring).

    Args: as ``Annealer``, plus ``adaptation`` (``StepAdaptation``); ``stream`` and
    ``temperature_scale`` as for one chain of several (optim/chains.py).
    """

    def __init__(
        self,
        space: ParameterSpace,
        step_k: np.ndarray,
        schedule: Schedule,
        seed: int,
        x0: np.ndarray,
        max_iterations: int | None = None,
        adaptation: StepAdaptation | None = None,
        stream: int | None = None,
        temperature_scale: float = 1.0,
    ) -> None:
        super().__init__(
            space, step_k, schedule, seed, x0, max_iterations, stream, temperature_scale
        )
        self.adaptation = adaptation or StepAdaptation()
        self.base_k = self.step_k.copy()
        self.groups = sorted(set(space.groups))
        self._group_of = np.array([self.groups.index(g) for g in space.groups])
        self.factors = np.ones(len(self.groups))
        self._moves = np.zeros(len(self.groups))
        self._accepted = np.zeros(len(self.groups))
        #: (candidates before the update, the factors assumed past it) while a batch
        #: asked past an update waits for its fitness
        self._speculative: tuple[int, np.ndarray] | None = None

    def ask(self, n: int = 1) -> np.ndarray:
        """As ``Annealer.ask``; a batch that reaches the next update (every ``window``-th
        iteration) is filled up to ``n`` with candidates of the iterations after it,
        speculatively: built with the factors the update gives if every candidate before
        it is rejected. ``tell`` keeps them only if that happened (then they are the very
        candidates those iterations would build); otherwise they are thrown away, and
        counted, like any look-ahead candidate. So look-ahead still never changes a run,
        and a batch on n threads never leaves one idle at an update."""
        if self._pending or not self.started:
            return super().ask(n)  # the first evaluation, or the error of an ask too many
        n = max(1, min(int(n), self.max_iterations - self.iteration))
        before = min(n, self.adaptation.window - self.iteration % self.adaptation.window)
        within = super().ask(before)
        if before == n:
            return within
        moves = self._moves.copy()
        for iteration in range(self.iteration + 1, self.iteration + before + 1):
            self._count_groups(moves, iteration)
        factors = self._updated_factors(moves, self._accepted)
        after = min(n - before, self.adaptation.window)
        first = self.iteration + before + 1
        current_k, self.step_k = self.step_k, self.base_k * factors[self._group_of]
        try:
            ahead = np.stack([self.candidate(first + j) for j in range(after)])
        finally:
            self.step_k = current_k
        self._speculative = (before, factors)
        self._pending = before + after
        return np.concatenate([within, ahead])

    def tell(self, fitness: np.ndarray) -> list[LogRow]:
        """As ``Annealer.tell``; at every ``window``-th iteration the factors change. The
        candidates asked past an update (``ask``) count as evaluated, and are told only
        if every one before the update was rejected."""
        speculative, self._speculative = self._speculative, None
        if speculative is None:
            return self._tell_within_window(fitness)
        fitness = np.atleast_1d(np.asarray(fitness, dtype=np.float64))
        if len(fitness) != self._pending:
            raise ValueError(f"expected {self._pending} fitness values, got {len(fitness)}")
        before, factors = speculative
        self._pending = before
        rows = self._tell_within_window(fitness[:before])
        ahead = fitness[before:]
        if any(row.accepted for row in rows) or not np.array_equal(self.factors, factors):
            self.evaluations += len(ahead)  # built on a state or steps that did not come
            return rows
        self._pending = len(ahead)
        return rows + self._tell_within_window(ahead)

    def _tell_within_window(self, fitness: np.ndarray) -> list[LogRow]:
        """``Annealer.tell`` of candidates that do not pass an update, then the update
        if the last one told reached it."""
        rows = super().tell(fitness)
        for row in rows:
            if row.iteration == 0:
                continue
            self._count_groups(self._moves, row.iteration)
            if row.accepted:
                self._count_groups(self._accepted, row.iteration)
        if self.started and self.iteration % self.adaptation.window == 0 and self.iteration:
            self._update()
        return rows

    def _count_groups(self, counts: np.ndarray, iteration: int) -> None:
        """Add ``iteration``'s moved parameters to ``counts``, per group."""
        np.add.at(counts, self._group_of[self._draws(iteration)[0]], 1.0)

    def _updated_factors(self, moves: np.ndarray, accepted: np.ndarray) -> np.ndarray:
        """The factors after an update with the window's ``moves`` and ``accepted`` per
        group (the one computation ``_update`` and ``ask``'s speculation share)."""
        a = self.adaptation
        moved = moves > 0
        rate = np.divide(accepted, moves, out=np.zeros_like(moves), where=moved)
        change = np.where(moved, np.exp(a.gain * (rate - a.target)), 1.0)
        return np.clip(self.factors * change, a.min_factor, a.max_factor)

    def _update(self) -> None:
        self.factors = self._updated_factors(self._moves, self._accepted)
        self.step_k = self.base_k * self.factors[self._group_of]
        self._moves[:] = 0.0
        self._accepted[:] = 0.0

    def state(self) -> dict[str, Any]:
        out = super().state()
        out["adaptation"] = {
            "settings": asdict(self.adaptation),
            "groups": self.groups,
            "factors": self.factors.tolist(),
            "moves": self._moves.tolist(),
            "accepted": self._accepted.tolist(),
        }
        return out

    def restore(self, state: dict[str, Any]) -> None:
        super().restore(state)
        saved = state.get("adaptation")
        if saved is None or list(saved["groups"]) != self.groups:
            raise ValueError("the checkpoint is not of an adaptive annealer of these groups")
        self.factors = np.asarray(saved["factors"], dtype=np.float64)
        self._moves = np.asarray(saved["moves"], dtype=np.float64)
        self._accepted = np.asarray(saved["accepted"], dtype=np.float64)
        self.step_k = self.base_k * self.factors[self._group_of]

    def factor_summary(self) -> dict[str, float]:
        """Each group's present factor on its step constant."""
        return {g: float(f) for g, f in zip(self.groups, self.factors, strict=True)}
