"""The annealing schedule of the paper (section 5).

Temperature starts at ``t_initial`` (1.0) and is multiplied by ``rate`` (0.9998)
every iteration until it reaches ``t_final`` (0.001)::

    T_i = t_initial * rate**i,  i = 0, 1, ...
    n_iterations = ceil(ln(t_final / t_initial) / ln(rate))

which is 34,536 iterations by default. Each move of a parameter in group g is
``d = r * d_max`` with ``r`` uniform in [-1, 1] and ``d_max = k_g * (T + 1)``, so
moves at T = 1 are twice as large as at T = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Schedule:
    """Temperature schedule and move rule.

    Attributes:
        t_initial: T at iteration 0.
        t_final: the annealing stops once T has fallen to this.
        rate: T is multiplied by this each iteration (0 < rate < 1).
        moves_per_iteration: M, how many parameters each iteration perturbs.
        fitness_scale: s in the acceptance probability exp(delta / (T * s)), in the
            fitness' own unit (metres for the spider): a candidate worse by s is
            kept with probability 1/e at T = 1.
    """

    t_initial: float = 1.0
    t_final: float = 0.001
    rate: float = 0.9998
    moves_per_iteration: int = 4
    fitness_scale: float = 0.05

    def __post_init__(self) -> None:
        if not 0.0 < self.rate < 1.0:
            raise ValueError(f"rate must be in (0, 1), got {self.rate}")
        if not 0.0 < self.t_final < self.t_initial:
            raise ValueError("need 0 < t_final < t_initial")
        if self.moves_per_iteration < 1 or self.fitness_scale <= 0:
            raise ValueError("moves_per_iteration must be >= 1 and fitness_scale > 0")

    @property
    def n_iterations(self) -> int:
        """Iterations until T <= t_final (T_n is the first temperature at or below it)."""
        return math.ceil(math.log(self.t_final / self.t_initial) / math.log(self.rate) - 1e-12)

    def temperature(self, iteration: int | np.ndarray) -> float | np.ndarray:
        """T at ``iteration`` (iteration 0 is the initial state, at t_initial).

        Computed with libm's ``math.pow``, not ``np.power``: numpy's power takes other
        code on CPUs with AVX-512 (SVML), whose last bits differ, and a run must not
        depend on the CPU it ran on (on a CPU without AVX-512 the two agree bit for bit).
        """
        if np.ndim(iteration) == 0:
            return self.t_initial * math.pow(self.rate, float(iteration))
        steps = np.asarray(iteration, dtype=np.float64)
        powers = [math.pow(self.rate, float(i)) for i in steps.ravel()]
        return self.t_initial * np.array(powers).reshape(steps.shape)

    def max_step(self, k: np.ndarray, temperature: float) -> np.ndarray:
        """d_max = k (T + 1), per parameter."""
        return k * (temperature + 1.0)

    def acceptance_probability(self, delta: float, temperature: float) -> float:
        """Metropolis probability of keeping a change of fitness ``delta`` (> 0 is better)."""
        if delta >= 0.0:
            return 1.0
        return math.exp(delta / (temperature * self.fitness_scale))

    def accepts(self, delta: float, temperature: float, u: float) -> bool:
        """The Metropolis test: a change of fitness ``delta`` is kept if it is no worse, or
        if the uniform number ``u`` falls below its acceptance probability."""
        return delta >= 0.0 or u < self.acceptance_probability(delta, temperature)
