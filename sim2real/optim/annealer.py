"""Simulated annealing, faithful to the paper's section 5, with an ask/tell interface.

Each iteration perturbs M parameters chosen at random (without repetition) by
``d = r * k_g * (T + 1)`` (``r`` uniform in [-1, 1], ``k_g`` the step constant of
the parameter's group), then keeps the candidate if it is better, or with the
Metropolis probability ``exp(delta / (T * s))`` if it is worse. The best state
ever seen is kept apart from the current one.

All randomness comes from one seed: iteration i draws its moves and its
acceptance number from ``numpy.random.default_rng([seed, i])``. Because an
iteration's random numbers do not depend on what happened before, ``ask(n)`` can
hand out the candidates of the next n iterations at once, each built on the
current state as if the ones before it were rejected; ``tell`` then keeps them
only up to the first accepted one. The run is the same, bit for bit, whatever
n is, and n candidates simulate in parallel on n cores.

Usage::

    annealer = Annealer(space, step_k, schedule, seed, x0)
    while not annealer.stop():
        candidates = annealer.ask(n)
        annealer.tell(evaluate(candidates))
    result = annealer.result()
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sim2real.optim.schedule import Schedule
from sim2real.optim.space import ParameterSpace

#: iterations whose draws an annealer keeps (more than any look-ahead asks at once)
DRAW_CACHE = 64


@dataclass(frozen=True)
class LogRow:
    """One iteration of the run, as written to anneal.csv.

    Attributes:
        iteration: 0 for the initial state, then 1, 2, ...
        temperature: T the iteration's move and acceptance used.
        fitness: fitness of the current state after the iteration.
        best_fitness: best fitness seen so far.
        accepted: whether the candidate became the current state.
        candidate_fitness: fitness of the iteration's candidate.
    """

    iteration: int
    temperature: float
    fitness: float
    best_fitness: float
    accepted: bool
    candidate_fitness: float


@dataclass(frozen=True)
class AnnealResult:
    """What ``Annealer.result()`` returns (named like pycma's result)."""

    xbest: np.ndarray
    fbest: float
    evaluations: int
    iterations: int
    stop: dict[str, float]


class Annealer:
    """One annealing chain.

    Args:
        space: the declared parameter space (bounds, periodic parameters).
        step_k: k per parameter (from its group), shape (n_params,).
        schedule: temperature schedule and acceptance scale.
        seed: the run's only source of randomness.
        x0: the initial state; it is evaluated by the first ``ask``/``tell``.
        max_iterations: stop after this many iterations (default: the schedule's
            length); the run also stops when T reaches t_final.
        stream: for one chain of several (optim/chains.py): iteration i then draws
            from ``default_rng([seed, stream, i])``, so every chain has its own numbers.
        temperature_scale: the chain runs at this multiple of the schedule's T (the
            rungs of a parallel-tempering ladder); 1 for a single chain.
    """

    def __init__(
        self,
        space: ParameterSpace,
        step_k: np.ndarray,
        schedule: Schedule,
        seed: int,
        x0: np.ndarray,
        max_iterations: int | None = None,
        stream: int | None = None,
        temperature_scale: float = 1.0,
    ) -> None:
        self.space, self.schedule, self.seed = space, schedule, int(seed)
        self.stream = None if stream is None else int(stream)
        self.temperature_scale = float(temperature_scale)
        self.step_k = np.asarray(step_k, dtype=np.float64)
        if self.step_k.shape != (space.size,):
            raise ValueError(f"step_k has shape {self.step_k.shape}, expected ({space.size},)")
        if schedule.moves_per_iteration > space.size:
            raise ValueError(
                f"moves_per_iteration {schedule.moves_per_iteration} exceeds the "
                f"{space.size} parameters"
            )
        limit = schedule.n_iterations
        self.max_iterations = limit if max_iterations is None else min(int(max_iterations), limit)
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be >= 1")
        self.x = space.project(np.asarray(x0, dtype=np.float64)).copy()
        self.f = -np.inf
        self.xbest, self.fbest = self.x.copy(), -np.inf
        self.iteration = 0  # iterations completed; 0 also before the initial evaluation
        self.evaluations = 0
        self.started = False
        self._pending = 0
        self._draw_cache: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}

    # --- the move and acceptance draws of one iteration -------------------------------

    def _draws(self, iteration: int) -> tuple[np.ndarray, np.ndarray, float]:
        """Iteration ``iteration``'s moved parameters, their r and its acceptance number,
        drawn once and kept while they may be asked again (ask, tell and the step
        adaptation each need them; a generator's construction is most of their cost)."""
        cached = self._draw_cache.get(iteration)
        if cached is not None:
            return cached
        key = [self.seed, iteration] if self.stream is None else [self.seed, self.stream, iteration]
        rng = np.random.default_rng(key)
        idx = rng.choice(self.space.size, size=self.schedule.moves_per_iteration, replace=False)
        r = rng.uniform(-1.0, 1.0, size=self.schedule.moves_per_iteration)
        u = float(rng.random())
        if len(self._draw_cache) >= DRAW_CACHE:
            self._draw_cache.clear()
        idx.flags.writeable = r.flags.writeable = False
        self._draw_cache[iteration] = (idx, r, u)
        return idx, r, u

    def temperature_of(self, iteration: int) -> float:
        """T used by ``iteration`` (>= 1): the first move runs at t_initial (times the
        chain's temperature scale)."""
        return self.temperature_scale * float(self.schedule.temperature(max(iteration - 1, 0)))

    def candidate(self, iteration: int) -> np.ndarray:
        """The candidate of ``iteration``, built on the current state."""
        idx, r, _ = self._draws(iteration)
        d_max = self.schedule.max_step(self.step_k[idx], self.temperature_of(iteration))
        x = self.x.copy()
        x[idx] += r * d_max
        return self.space.project(x)

    # --- ask / tell / stop / result ---------------------------------------------------

    def ask(self, n: int = 1) -> np.ndarray:
        """Candidates (n', n_params) for the next n' <= n iterations.

        The first call returns the initial state alone, to be evaluated.
        """
        if self._pending:
            raise RuntimeError("tell() the previous candidates before asking again")
        if not self.started:
            self._pending = 1
            return self.x[None].copy()
        n = max(1, min(int(n), self.max_iterations - self.iteration))
        self._pending = n
        return np.stack([self.candidate(self.iteration + 1 + j) for j in range(n)])

    def tell(self, fitness: np.ndarray) -> list[LogRow]:
        """Report the fitness of the asked candidates; returns the iterations done."""
        fitness = np.atleast_1d(np.asarray(fitness, dtype=np.float64))
        if len(fitness) != self._pending:
            raise ValueError(f"expected {self._pending} fitness values, got {len(fitness)}")
        self._pending = 0
        self.evaluations += len(fitness)
        if not self.started:
            self.started = True
            self.f = self.fbest = float(fitness[0])
            t0 = self.temperature_scale * self.schedule.t_initial
            row = LogRow(0, t0, self.f, self.fbest, True, self.f)
            return [row]
        rows = []
        for f_new in fitness:
            iteration = self.iteration + 1
            temperature = self.temperature_of(iteration)
            _, _, u = self._draws(iteration)
            f_new = float(f_new)
            delta = f_new - self.f
            accepted = self.schedule.accepts(delta, temperature, u)
            if accepted:
                self.x = self.candidate(iteration)
                self.f = f_new
                if f_new > self.fbest:
                    self.xbest, self.fbest = self.x.copy(), f_new
            self.iteration = iteration
            rows.append(LogRow(iteration, temperature, self.f, self.fbest, accepted, f_new))
            if accepted:
                break  # the later candidates were built on the state just replaced
        return rows

    def stop(self) -> dict[str, float]:
        """Why the run is over ({} while it goes on), as data."""
        if not self.started:
            return {}
        if self.iteration >= self.max_iterations:
            reasons = {"iterations": float(self.iteration)}
            if self.max_iterations == self.schedule.n_iterations:
                reasons["t_final"] = self.schedule.t_final
            return reasons
        return {}

    def state(self) -> dict[str, Any]:
        """Everything needed to continue the chain, as JSON-safe data.

        The random numbers need no state of their own: iteration i always draws from
        ``default_rng([seed, i])``, so the position in the schedule is the RNG state.
        """
        if self._pending:
            raise RuntimeError("cannot save an annealer between ask() and tell()")
        return {
            "seed": self.seed,
            "iteration": self.iteration,
            "evaluations": self.evaluations,
            "started": self.started,
            "max_iterations": self.max_iterations,
            "x": self.x.tolist(),
            "f": self.f,
            "xbest": self.xbest.tolist(),
            "fbest": self.fbest,
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from ``state()`` (same space, schedule and seed)."""
        if int(state["seed"]) != self.seed or int(state["max_iterations"]) != self.max_iterations:
            raise ValueError("the checkpoint belongs to another seed or schedule")
        self.iteration = int(state["iteration"])
        self.evaluations = int(state["evaluations"])
        self.started = bool(state["started"])
        self.x = np.asarray(state["x"], dtype=np.float64)
        self.f = float(state["f"])
        self.xbest = np.asarray(state["xbest"], dtype=np.float64)
        self.fbest = float(state["fbest"])
        self._pending = 0

    def result(self) -> AnnealResult:
        return AnnealResult(
            xbest=self.xbest.copy(),
            fbest=self.fbest,
            evaluations=self.evaluations,
            iterations=self.iteration,
            stop=self.stop(),
        )
