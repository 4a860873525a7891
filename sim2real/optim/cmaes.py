"""CMA-ES (pycma) behind the optimizers' ask / tell / stop / result / state / restore.

A baseline beside the annealer (issue 19): ``pip install 'sim2real[cma]'``; pycma is
imported only when a ``CMAES`` is built. The search runs in the unit cube: parameter i is
``lower_i + z_i * (upper_i - lower_i)``, so ``sigma0`` (0.25) is that fraction of each
bound's width, pycma's ``BoundTransform`` keeps the bounded coordinates inside [0, 1], and
periodic ones (phases) are left unbounded and wrapped into their range by
``ParameterSpace.project`` before they are evaluated (``bound_phases``: boxed in their
declared range like the others instead, a variant ``bench optimizers`` measures).

Fitness is maximised here, as everywhere in sim2real; pycma minimises, so it is told
``-fitness``. Like the annealer, the first ``ask`` returns the start ``x0`` alone, to be
evaluated (one evaluation, counted); every later one returns a generation of ``popsize``
candidates sampled around the distribution mean, which starts at ``x0``.

In anneal.csv a generation is one row: ``temperature`` holds CMA's step size sigma (a
fraction of the bound widths), ``fitness`` the generation's median, ``candidate_fitness``
its best, ``accepted`` whether it improved the best so far.

Randomness: pycma draws from numpy's global generator; ``CMAES`` swaps in a generator of
its own (seeded from ``seed``) around every pycma call and puts the global one back, so the
run depends on the seed alone. The state is JSON-safe data, never a pickle: the seed and
every generation's fitness. ``restore`` replays them through a fresh pycma (its samples
depend only on the seed and the fitness told so far), which ends in pycma's exact state
on the same numpy build; the replay checks its best against the saved one.
"""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np

from sim2real.errors import ConfigError
from sim2real.optim.annealer import AnnealResult, LogRow
from sim2real.optim.space import ParameterSpace

#: the default population (candidates per generation), as measured in issue 19
POPSIZE = 16
#: the default initial step size, as a fraction of each bound's width
SIGMA0 = 0.25
#: the seed stream of CMA's generator (the annealer's start uses [seed, 0])
CMA_STREAM = 1_000_033


def import_cma() -> Any:
    """pycma, or a ConfigError that says how to install it."""
    try:
        import cma
    except ImportError as exc:
        raise ConfigError(
            "--optimizer cma needs pycma: pip install 'sim2real[cma]' (or use --optimizer anneal)"
        ) from exc
    return cma


class CMAES:
    """CMA-ES over ``space`` from ``x0``, maximising.

    Args:
        space: the declared parameter space (bounds, periodic parameters).
        x0: the start (the annealer's: the controller's initial draw, or ``--init``).
        seed: the run's only source of randomness.
        max_iterations: generations after the evaluation of ``x0`` (each ``popsize``
            candidates); pycma's own stopping rules (tolx, tolfun, ...) may end it sooner.
        popsize: candidates per generation.
        sigma0: initial step size, a fraction of each bound's width.
        bound_phases: box the periodic parameters in their declared range too (pycma's
            BoundTransform) instead of leaving them unbounded and wrapping them.
    """

    def __init__(
        self,
        space: ParameterSpace,
        x0: np.ndarray,
        seed: int,
        max_iterations: int,
        popsize: int = POPSIZE,
        sigma0: float = SIGMA0,
        bound_phases: bool = False,
    ) -> None:
        if max_iterations < 1 or popsize < 2 or not sigma0 > 0.0:
            raise ValueError("need max_iterations >= 1, popsize >= 2 and sigma0 > 0")
        self.cma = import_cma()
        self.space, self.seed = space, int(seed)
        self.max_iterations, self.popsize, self.sigma0 = int(max_iterations), int(popsize), sigma0
        self.bound_phases = bool(bound_phases)
        self.width = space.upper - space.lower
        self.x0 = space.project(np.asarray(x0, dtype=np.float64)).copy()
        self.iteration = 0  # generations completed
        self.evaluations = 0
        self.started = False
        self.f = self.f0 = -np.inf  # f0: the fitness of x0
        self.xbest, self.fbest = self.x0.copy(), -np.inf
        self.history: list[list[float]] = []  # every generation's fitness, for state()
        self._pending: np.ndarray | None = None  # the asked points, in pycma's coordinates
        self._blas: Any = None  # threadpoolctl's controller; False: not installed
        self._build()

    @property
    def version(self) -> str:
        return str(self.cma.__version__)

    def settings(self) -> dict[str, Any]:
        """What the policy's provenance records about the optimizer."""
        return {
            "name": "cma",
            "pycma": self.version,
            "popsize": self.popsize,
            "sigma0": self.sigma0,
            "sigma0_unit": "fraction of each bound's width",
            "generations": self.max_iterations,
            "periodic": "bounded" if self.bound_phases else "unbounded, wrapped into range",
        }

    def _build(self) -> None:
        bounded = ~np.asarray(self.space.periodic, dtype=bool) | self.bound_phases
        lower = [0.0 if b else None for b in bounded]
        upper = [1.0 if b else None for b in bounded]
        options = {
            "popsize": self.popsize,
            "bounds": [lower, upper] if bounded.any() else [None, None],
            "seed": np.nan,  # "do nothing": the generator is ours (_call)
            "maxiter": self.max_iterations,
            "verbose": -10,  # silent, and no cma_signals.in read from the working folder
            "verb_log": 0,
            "verb_disp": 0,
        }
        self._rng_state = np.random.RandomState(
            np.random.SeedSequence([self.seed, CMA_STREAM]).generate_state(4)
        ).get_state()
        z0 = (self.x0 - self.space.lower) / self.width
        self.es = self._call(self.cma.CMAEvolutionStrategy, z0.tolist(), self.sigma0, options)

    def _call(self, function: Any, *args: Any) -> Any:
        """``function(*args)`` with numpy's global generator swapped for this run's, and
        BLAS on one thread (see ``_one_blas_thread``)."""
        outer = np.random.get_state()
        np.random.set_state(self._rng_state)
        try:
            with self._one_blas_thread():
                return function(*args)
        finally:
            self._rng_state = np.random.get_state()
            np.random.set_state(outer)

    def _one_blas_thread(self) -> Any:
        """A context that holds BLAS to one thread (threadpoolctl, in the cma extra).

        pycma's eigendecomposition is small (n_params squared); OpenBLAS's worker threads
        then keep spinning and take the cores from MuJoCo's: measured on the spider (80
        parameters, 16 candidates of 0.5 s, 2 cores), 9 ms of pycma and 91 ms of
        simulation per generation with them, 2.8 ms and 59 ms on one thread.
        """
        if self._blas is None:
            try:
                from threadpoolctl import ThreadpoolController
            except ImportError:
                self._blas = False
            else:
                self._blas = ThreadpoolController()
        if self._blas is False:
            return contextlib.nullcontext()
        return self._blas.limit(limits=1, user_api="blas")

    def _to_params(self, z: np.ndarray) -> np.ndarray:
        return self.space.project(self.space.lower + z * self.width)

    # --- ask / tell / stop / result ---------------------------------------------------

    def ask(self, n: int = 1) -> np.ndarray:
        """``x0`` alone the first time, then one generation, (popsize, n_params); ``n``
        (the annealer's look-ahead) is not used."""
        del n
        if self._pending is not None:
            raise RuntimeError("tell() the previous candidates before asking again")
        if not self.started:
            self._pending = np.empty((0, self.space.size))
            return self.x0[None].copy()
        self._pending = np.asarray(self._call(self.es.ask), dtype=np.float64)
        return np.stack([self._to_params(z) for z in self._pending])

    def tell(self, fitness: np.ndarray) -> list[LogRow]:
        """Report the fitness of the asked candidates (higher is better); one row."""
        fitness = np.atleast_1d(np.asarray(fitness, dtype=np.float64))
        if self._pending is None:
            raise RuntimeError("ask() before tell()")
        expected = max(1, len(self._pending))
        if len(fitness) != expected:
            raise ValueError(f"expected {expected} fitness values, got {len(fitness)}")
        asked, self._pending = self._pending, None
        self.evaluations += len(fitness)
        if not self.started:
            self.started = True
            self.f = self.fbest = self.f0 = float(fitness[0])
            return [LogRow(0, self.sigma0, self.f, self.fbest, True, self.f)]
        self._call(self.es.tell, list(asked), (-_finite(fitness)).tolist())
        self.history.append(fitness.tolist())
        self.iteration += 1
        best = int(np.argmax(fitness))
        improved = bool(fitness[best] > self.fbest)
        if improved:
            self.xbest, self.fbest = self._to_params(asked[best]), float(fitness[best])
        self.f = float(np.median(fitness))
        sigma = float(self.es.sigma)
        return [LogRow(self.iteration, sigma, self.f, self.fbest, improved, float(fitness[best]))]

    def stop(self) -> dict[str, float]:
        """Why the run is over ({} while it goes on): ``iterations`` or pycma's reasons."""
        if not self.started:
            return {}
        if self.iteration >= self.max_iterations:
            return {"iterations": float(self.iteration)}
        return {str(k): float(v) for k, v in self.es.stop().items() if k != "maxiter"}

    def result(self) -> AnnealResult:
        return AnnealResult(
            xbest=self.xbest.copy(),
            fbest=self.fbest,
            evaluations=self.evaluations,
            iterations=self.iteration,
            stop=self.stop(),
        )

    # --- state / restore --------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """Everything needed to continue, as JSON-safe data (see the module docstring)."""
        if self._pending is not None:
            raise RuntimeError("cannot save CMA-ES between ask() and tell()")
        return {
            "optimizer": "cma",
            "seed": self.seed,
            "popsize": self.popsize,
            "sigma0": self.sigma0,
            "max_iterations": self.max_iterations,
            "started": self.started,
            "f0": self.f0,
            "generations": self.history,
            "xbest": self.xbest.tolist(),
            "fbest": self.fbest,
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from ``state()`` (same space, start and seed): replay its generations."""
        mine = (self.seed, self.popsize, self.sigma0, self.max_iterations)
        theirs = (state.get("seed"), state.get("popsize"), state.get("sigma0"))
        if state.get("optimizer") != "cma" or (*theirs, state.get("max_iterations")) != mine:
            raise ValueError("the checkpoint belongs to another optimizer, seed or budget")
        self.iteration, self.evaluations, self.history = 0, 0, []
        self.started, self._pending = False, None
        self.f = self.f0 = self.fbest = -np.inf
        self.xbest = self.x0.copy()
        self._build()
        if not state["started"]:
            return
        self.ask()
        self.tell(np.array([state["f0"]]))
        for fitness in state["generations"]:
            self.ask()
            self.tell(np.asarray(fitness, dtype=np.float64))
        if self.fbest != float(state["fbest"]) or not np.array_equal(
            self.xbest, np.asarray(state["xbest"], dtype=np.float64)
        ):
            raise ValueError(
                "the checkpoint's CMA-ES run does not replay on this machine (another numpy "
                "or pycma build?); start a new run"
            )


def _finite(fitness: np.ndarray) -> np.ndarray:
    """Non-finite fitness (never expected: diverged episodes score worst) ranked last."""
    if np.all(np.isfinite(fitness)):
        return fitness
    finite = fitness[np.isfinite(fitness)]
    worst = float(finite.min()) - 1.0 if len(finite) else 0.0
    return np.where(np.isfinite(fitness), fitness, worst)
