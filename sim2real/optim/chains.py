"""K annealing chains in lockstep: the paper's future work, parallel simulated annealing.

Every iteration each chain proposes one candidate; the K candidates are simulated
together (one batched call over all threads, or spread over Ray workers), then
each chain accepts or rejects its own. Every ``exchange_every`` iterations the
chains share what they found, by one of two schemes:

- ``independent``: every chain adopts the best state any chain has seen so far
  (independent searches that periodically restart from the leader);
- ``tempering``: chain k runs at ``T * ladder**(k / (K - 1))`` (chain 0 at the
  schedule's T, the hottest at ``ladder`` times it); neighbouring chains swap
  their states with the Metropolis probability
  ``min(1, exp((f_j - f_i) * (1/T_i - 1/T_j) / s))``, so good states sink to the
  cold chains while hot ones keep exploring;
- ``batch``: one annealing chain that tries K candidates per iteration. Every chain
  proposes its move from the one shared current state; the best of the K candidates is
  put to the Metropolis test against that state (with its own random number), and every
  chain moves to it if it passes. Each chain also applies the test to its own candidate,
  which only feeds its step adaptation and the best seen (``exchange_every`` must be 1).

Chain k draws its moves from ``default_rng([seed, k, i])`` and exchange n (the batch
scheme's test of iteration n) from ``default_rng([seed, EXCHANGE_STREAM, n])``: the run
depends on the seed only, not on threads, engines or machines. ``ChainSet`` offers the
Annealer's interface (ask/tell/stop/result/state/restore), so the run loop drives either.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sim2real.optim.adaptive import AdaptiveAnnealer, StepAdaptation
from sim2real.optim.annealer import Annealer, AnnealResult, LogRow
from sim2real.optim.schedule import Schedule
from sim2real.optim.space import ParameterSpace

SCHEMES = ("independent", "tempering", "batch")
#: the random stream of the exchanges (chains use streams 0 .. K-1)
EXCHANGE_STREAM = 1_000_003


class ChainSet:
    """K chains of one schedule, advanced together.

    Args:
        space, step_k, schedule, seed, max_iterations: as for Annealer (per chain).
        x0: (K, n_params) initial states, one per chain.
        scheme: ``independent`` or ``tempering``.
        exchange_every: iterations between exchanges.
        ladder: with tempering, the hottest chain's temperature over the coldest's.
        adaptation: each chain adapts its step sizes per group (optim/adaptive.py);
            None: the paper's fixed steps.
    """

    def __init__(
        self,
        space: ParameterSpace,
        step_k: np.ndarray,
        schedule: Schedule,
        seed: int,
        x0: np.ndarray,
        max_iterations: int | None = None,
        scheme: str = "independent",
        exchange_every: int = 1,
        ladder: float = 10.0,
        adaptation: StepAdaptation | None = None,
    ) -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r}; valid: {', '.join(SCHEMES)}")
        x0 = np.atleast_2d(np.asarray(x0, dtype=np.float64))
        k = len(x0)
        if k < 2:
            raise ValueError("a ChainSet needs at least 2 chains; use Annealer for one")
        if exchange_every < 1 or ladder < 1.0:
            raise ValueError("exchange_every must be >= 1 and ladder >= 1")
        if scheme == "batch" and exchange_every != 1:
            raise ValueError(
                "the batch scheme shares one state every iteration; drop exchange_every "
                f"({exchange_every})"
            )
        self.scheme, self.exchange_every, self.ladder = scheme, int(exchange_every), float(ladder)
        self.seed, self.schedule = int(seed), schedule
        # libm's pow (Python's **), not numpy's, which differs on AVX-512 CPUs (schedule.py)
        scales = [
            float(ladder) ** (i / (k - 1)) if scheme == "tempering" else 1.0 for i in range(k)
        ]
        self.chains: list[Annealer] = [
            Annealer(space, step_k, schedule, seed, x0[i], max_iterations, i, scales[i])
            if adaptation is None
            else AdaptiveAnnealer(
                space, step_k, schedule, seed, x0[i], max_iterations, adaptation, i, scales[i]
            )
            for i in range(k)
        ]
        self.max_iterations = self.chains[0].max_iterations
        self.exchanges = 0
        self.swaps_proposed = 0
        self.swaps_accepted = 0

    @property
    def n_chains(self) -> int:
        return len(self.chains)

    @property
    def iteration(self) -> int:
        return self.chains[0].iteration

    @property
    def evaluations(self) -> int:
        return sum(chain.evaluations for chain in self.chains)

    @property
    def f(self) -> float:
        """The best current fitness over the chains."""
        return max(chain.f for chain in self.chains)

    @property
    def fbest(self) -> float:
        return max(chain.fbest for chain in self.chains)

    # --- ask / tell ------------------------------------------------------------------

    def ask(self, n: int = 1) -> np.ndarray:
        """One candidate per chain, (K, n_params); ``n`` (look-ahead) is not used."""
        del n
        return np.concatenate([chain.ask(1) for chain in self.chains])

    def tell(self, fitness: np.ndarray) -> list[LogRow]:
        """Fitness of the K candidates; returns one row for the lockstep iteration.

        The row's temperature is the coldest chain's, its fitness the best current one,
        ``accepted`` whether any chain moved (batch: whether the shared state moved), its
        candidate fitness the best candidate's.
        """
        fitness = np.asarray(fitness, dtype=np.float64).reshape(self.n_chains)
        if self.scheme == "batch":
            rows, moved = self._tell_batch(fitness)
        else:
            rows = [chain.tell(fitness[i : i + 1])[0] for i, chain in enumerate(self.chains)]
            moved = any(row.accepted for row in rows)
        iteration = rows[0].iteration
        if self.scheme != "batch" and iteration > 0 and iteration % self.exchange_every == 0:
            self._exchange()
        return [
            LogRow(
                iteration=iteration,
                temperature=rows[0].temperature,
                fitness=self.f,
                best_fitness=self.fbest,
                accepted=moved,
                candidate_fitness=float(np.max(fitness)),
            )
        ]

    def _tell_batch(self, fitness: np.ndarray) -> tuple[list[LogRow], bool]:
        """The batch scheme's iteration (module docstring): the chains' rows and whether
        the shared state moved; the starts' evaluation leaves every chain at the best
        start."""
        first, best = self.chains[0], int(np.argmax(fitness))
        started, iteration = first.started, first.iteration + 1
        # what the best candidate was: before the chains' own tests move them
        proposal = self.chains[best].candidate(iteration) if started else self.chains[best].x
        shared_x, shared_f = first.x.copy(), first.f
        rows = [chain.tell(fitness[i : i + 1])[0] for i, chain in enumerate(self.chains)]
        moved = True  # the starts: every chain takes the best one
        if started:
            delta = float(fitness[best]) - shared_f
            u = float(np.random.default_rng([self.seed, EXCHANGE_STREAM, iteration]).random())
            temperature = first.temperature_of(iteration)
            moved = self.schedule.accepts(delta, temperature, u)
        if moved:
            shared_x, shared_f = proposal, float(fitness[best])
        for chain in self.chains:
            chain.x, chain.f = shared_x.copy(), shared_f
        return rows, moved

    def _exchange(self) -> None:
        rng = np.random.default_rng([self.seed, EXCHANGE_STREAM, self.exchanges])
        if self.scheme == "independent":
            leader = max(self.chains, key=lambda chain: chain.fbest)
            for chain in self.chains:
                chain.x, chain.f = leader.xbest.copy(), leader.fbest
        else:
            # even exchanges pair chains (0,1), (2,3), ...; odd ones (1,2), (3,4), ...
            for i in range(self.exchanges % 2, self.n_chains - 1, 2):
                cold, hot = self.chains[i], self.chains[i + 1]
                t_cold = cold.temperature_of(cold.iteration)
                t_hot = hot.temperature_of(hot.iteration)
                exponent = (hot.f - cold.f) * (1.0 / t_cold - 1.0 / t_hot)
                exponent /= self.schedule.fitness_scale
                self.swaps_proposed += 1
                u = float(rng.random())
                if exponent >= 0.0 or u < math.exp(exponent):
                    cold.x, hot.x = hot.x, cold.x
                    cold.f, hot.f = hot.f, cold.f
                    self.swaps_accepted += 1
        self.exchanges += 1

    # --- stop / result / state --------------------------------------------------------

    def stop(self) -> dict[str, float]:
        return self.chains[0].stop()

    def result(self) -> AnnealResult:
        leader = max(self.chains, key=lambda chain: chain.fbest)
        return AnnealResult(
            xbest=leader.xbest.copy(),
            fbest=leader.fbest,
            evaluations=self.evaluations,
            iterations=self.iteration,
            stop=self.stop(),
        )

    def state(self) -> dict[str, Any]:
        """Every chain's state and the exchange counters, as JSON-safe data."""
        return {
            "scheme": self.scheme,
            "exchanges": self.exchanges,
            "swaps_proposed": self.swaps_proposed,
            "swaps_accepted": self.swaps_accepted,
            "chains": [chain.state() for chain in self.chains],
        }

    def restore(self, state: dict[str, Any]) -> None:
        if state.get("scheme") != self.scheme or len(state["chains"]) != self.n_chains:
            raise ValueError("the checkpoint belongs to another scheme or number of chains")
        for chain, chain_state in zip(self.chains, state["chains"], strict=True):
            chain.restore(chain_state)
        self.exchanges = int(state["exchanges"])
        self.swaps_proposed = int(state["swaps_proposed"])
        self.swaps_accepted = int(state["swaps_accepted"])
