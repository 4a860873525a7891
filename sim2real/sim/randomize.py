"""Domain randomization: randomized copies of a character's model, one per simulation.

``anneal --randomize`` evaluates every candidate on the ``[randomize] copies`` of
the task.toml and scores their mean (``score = "worst"``: the copy it does worst
on; ``"mean-spread"``: the mean less the best-minus-worst spread). Copy 0 is the
nominal model; the others scale the bodies' masses (and inertias), the ground
friction, the servos' kp and joint friction by draws from their ranges, and delay
the commands by 0, 1, ... control steps. The copies are drawn once per run from
``default_rng([seed, 11])``, so every candidate meets the same copies and
annealing compares like with like. The draws are stratified (a Latin hypercube):
with m randomized copies each range is cut into m equal parts and every part holds
one copy, so three or four copies still reach both ends of every range instead of,
by chance, bunching near the nominal value.

The copies reach the simulations as mujoco.batch per-simulation fields
(``Batch.expand``). On a terrain other than flat with ``terrain_seeds`` on, copy k
also rides its own layout (seed ``terrain_seed + k``): the batch then runs each
simulation on a model of its own (``Batch.set_models``), edited the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from sim2real.config import RandomizeConfig


@dataclass(frozen=True)
class Variants:
    """The randomized copies of one run; every array is (copies,).

    Attributes:
        mass: body mass and inertia scale. friction: geom sliding friction scale.
        kp: servo position gain scale. joint_friction: actuated joints' frictionloss scale.
        latency_s: command latency [s]. terrain_seed: each copy's terrain layout.
    """

    mass: np.ndarray
    friction: np.ndarray
    kp: np.ndarray
    joint_friction: np.ndarray
    latency_s: np.ndarray
    terrain_seed: np.ndarray

    @property
    def copies(self) -> int:
        return len(self.mass)

    def summary(self) -> dict[str, list[float]]:
        """The copies as JSON lists (recorded in the policy's provenance)."""
        return {key: [float(v) for v in getattr(self, key)] for key in self.__dataclass_fields__}


def draw_variants(
    config: RandomizeConfig, seed: int, control_dt: float, terrain_seed: int = 0
) -> Variants:
    """The run's copies: copy 0 nominal, the others stratified draws from
    ``default_rng([seed, 11])``."""
    n = config.copies
    rng = np.random.default_rng([seed, 11])

    m = n - 1  # randomized copies; copy 0 is nominal

    def stratified() -> np.ndarray:
        """m values in [0, 1), one in each of m equal parts, in random order."""
        return (rng.permutation(m) + rng.uniform(size=m)) / max(m, 1)

    def scaled(bounds: tuple[float, float]) -> np.ndarray:
        return np.concatenate([[1.0], bounds[0] + (bounds[1] - bounds[0]) * stratified()])

    mass = scaled(config.mass_scale)
    friction = scaled(config.friction_scale)
    kp = scaled(config.kp_scale)
    joint_friction = scaled(config.joint_friction_scale)
    low, high = config.latency_steps
    steps = np.minimum(low + np.floor(stratified() * (high - low + 1)), high)
    latency = np.concatenate([[0.0], steps]) * control_dt
    seeds = terrain_seed + (np.arange(n) if config.terrain_seeds else np.zeros(n, dtype=int))
    return Variants(mass, friction, kp, joint_friction, latency, seeds)


def _servo_dofs(model: mujoco.MjModel) -> np.ndarray:
    return model.jnt_dofadr[model.actuator_trnid[:, 0]]


def randomized_fields(
    model: mujoco.MjModel, variants: Variants, copy: np.ndarray
) -> dict[str, Any]:
    """Per-simulation values of the randomized fields, for simulations of copies ``copy``.

    Returns a dict from MjModel field name to an (n, ...) array built from ``model``'s
    own values.
    """
    n = len(copy)
    dofs = _servo_dofs(model)

    def tiled(name: str) -> np.ndarray:
        return np.repeat(getattr(model, name)[None], n, axis=0).astype(np.float64)

    mass, inertia = tiled("body_mass"), tiled("body_inertia")
    mass *= variants.mass[copy, None]
    inertia *= variants.mass[copy, None, None]
    friction = tiled("geom_friction")
    friction[:, :, 0] *= variants.friction[copy, None]
    gain, bias = tiled("actuator_gainprm"), tiled("actuator_biasprm")
    gain[:, :, 0] *= variants.kp[copy, None]
    bias[:, :, 1] *= variants.kp[copy, None]
    frictionloss = tiled("dof_frictionloss")
    frictionloss[:, dofs] *= variants.joint_friction[copy, None]
    delay = tiled("actuator_delay")
    delay[:] = model.actuator_delay[None] + variants.latency_s[copy, None]
    return {
        "body_mass": mass,
        "body_inertia": inertia,
        "geom_friction": friction,
        "actuator_gainprm": gain,
        "actuator_biasprm": bias,
        "dof_frictionloss": frictionloss,
        "actuator_delay": delay,
    }


def apply_variants(
    batch: Any, model: mujoco.MjModel, variants: Variants, terrain_models: list | None = None
) -> None:
    """Give simulation i of ``batch`` copy ``i % variants.copies`` of ``model``.

    Args:
        terrain_models: one compiled model per copy (its own terrain); None: every copy
            is ``model`` with its fields randomized through ``Batch.expand``.
    """
    copy = np.arange(batch.nsim) % variants.copies
    if terrain_models is None:
        for name, values in randomized_fields(model, variants, copy).items():
            batch.expand(name)[:] = values
        batch.set_const()
        return
    per_copy = []
    for k, base in enumerate(terrain_models):
        edited = base.__copy__()
        for name, values in randomized_fields(base, variants, np.array([k])).items():
            getattr(edited, name)[:] = values[0]
        mujoco.mj_setConst(edited, mujoco.MjData(edited))
        per_copy.append(edited)
    batch.set_models([per_copy[k] for k in copy])
