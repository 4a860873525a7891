"""The task.toml schema: a character's task file -> frozen, validated dataclasses.

Every error names the file and the key (``models/spider/task.toml: [anneal] rate``)
and says what a valid value looks like. Unknown keys are refused, so a typo is
caught on the desk, not on the robot.

The ``[controller]`` table is kept unread (``TaskConfig.controller``): each controller
type owns its section, and ``sim2real.controllers.registry.controller_config``
validates it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sim2real.config.toml_table import TomlTable, read_toml
from sim2real.errors import ConfigError


@dataclass(frozen=True)
class AnnealConfig:
    """The annealing schedule of the paper's section 5, its step sizes, and the starts.

    Attributes:
        episodes_per_candidate: each candidate rides this many episodes from different
            starts; its fitness is their mean (1: the home keyframe only).
        start_heading_rad, start_lateral_m, start_speed: the starts are drawn once per run
            from its seed: a turn in [-x, x] [rad], a shift across the floor (world y) in
            [-x, x] [m], a speed [m/s] from the range (None: the home speed). The first
            episode always starts from the home keyframe itself.
    """

    t_initial: float
    t_final: float
    rate: float
    moves_per_iteration: int
    fitness_scale: float
    step: dict[str, float]
    episodes_per_candidate: int = 1
    start_heading_rad: float = 0.0
    start_lateral_m: float = 0.0
    start_speed: tuple[float, float] | None = None


@dataclass(frozen=True)
class FitnessConfig:
    """Which task scores the episode, the weights of its penalty terms, and what is a fall.

    Attributes:
        lateral_penalty, flip_penalty, flip_up_z: the spider's score (tasks/spider.py).
        fall_up_z: a riding episode ends when the root's up axis has a world z below this.
        fall_body, fall_height: ... or when this body is less than fall_height [m] above
            the root (tasks/ride.py). An empty fall_body disables the test.
        effort_penalty: fitness lost per unit of effort, each servo's mean squared load over
            the episode above ``effort_free``, summed over the servos (tasks/base.py
            ``effort_cost``); 0 (the default) turns the term off.
        effort_free: effort up to this costs nothing; only the excess is penalised (a gait
            whose servos stay cool enough is not pushed further towards standing).
        fall_penalty: fitness [m] a riding episode loses when it ends in a fall, so that
            staying up counts beyond the distance it adds; 0 (the default) turns it off.
    """

    type: str
    lateral_penalty: float = 0.0
    flip_penalty: float = 0.0
    flip_up_z: float = 0.0
    fall_up_z: float = -1.0
    fall_body: str = ""
    fall_height: float = 0.0
    effort_penalty: float = 0.0
    effort_free: float = 0.0
    fall_penalty: float = 0.0


@dataclass(frozen=True)
class UrdfConfig:
    """The servo model given to a URDF model's limited joints (URDF has no actuators).

    Defaults: the spider's Dynamixel XL430-W250 (models/spider/README.md).

    Attributes:
        kp: position gain [N·m/rad]. kv: damping gain [N·m·s/rad].
        force: torque limit [N·m] of joints whose URDF ``<limit effort>`` is 0.
        armature: reflected rotor inertia [kg·m²] added to every actuated joint.
    """

    kp: float = 5.16
    kv: float = 0.26
    force: float = 1.4
    armature: float = 0.0053


@dataclass(frozen=True)
class RandomizeConfig:
    """``[randomize]``: the randomized copies ``anneal --randomize`` evaluates each candidate on.

    Copy 0 is the nominal model; the others are drawn once per run from its seed,
    stratified over each range so that a few copies still span it (sim/randomize.py).

    Attributes:
        copies: copies of the model each candidate is evaluated on.
        score: how a candidate's copies make its fitness: ``"mean"`` (their mean),
            ``"worst"`` (the copy it does worst on: a gait that must hold on every copy)
            or ``"mean-spread"`` (the mean less the spread, best minus worst copy: a gait
            that walks alike whatever the servos).
        mass_scale: every body's mass and inertia are scaled by a draw from this range.
        friction_scale: every geom's sliding friction (contact with the ground).
        kp_scale: every servo's position gain (actuator kp).
        joint_friction_scale: every actuated joint's static friction (frictionloss).
        kv_scale: every servo's velocity gain (actuator kv).
        damping_scale: every actuated joint's damping (the servo's torque-speed line).
        latency_steps: command latency, a whole number of control steps in this range.
        latency_s: instead of ``latency_steps``, a latency range [s] added to the model's
            own (it may be negative around a fitted latency; the total is kept >= 0).
            Set by ``around_fit`` (sim/randomize.py), not read from task.toml.
        terrain_seeds: on a terrain other than flat, copy k rides the layout of seed
            terrain_seed + k.
        fit_sigmas, fit_min_spread, fit_min_latency_s: with ``anneal --randomize
            --servo-params FIT`` where FIT holds an ``[uncertainty]`` table (sysid's
            servo_fit.toml), the servo ranges are centred on the fit and span
            ``fit_sigmas`` times its uncertainty, at least ± ``fit_min_spread`` (relative)
            and ± ``fit_min_latency_s`` [s]; ``fit_copies`` copies (the fit and
            fit_copies - 1 draws: a fit is known well enough that a few copies span it).
    """

    copies: int = 4
    score: str = "mean"
    mass_scale: tuple[float, float] = (0.85, 1.15)
    friction_scale: tuple[float, float] = (0.7, 1.3)
    kp_scale: tuple[float, float] = (0.6, 1.1)
    joint_friction_scale: tuple[float, float] = (0.5, 2.5)
    latency_steps: tuple[int, int] = (0, 2)
    terrain_seeds: bool = True
    kv_scale: tuple[float, float] = (1.0, 1.0)
    damping_scale: tuple[float, float] = (1.0, 1.0)
    latency_s: tuple[float, float] | None = None
    fit_sigmas: float = 2.0
    fit_min_spread: float = 0.1
    fit_min_latency_s: float = 0.01
    fit_copies: int = 3


@dataclass(frozen=True)
class TaskConfig:
    """Everything a character's task.toml says, validated.

    Attributes:
        path: the task.toml file.
        folder: the character's model folder.
        control_dt: control period [s]. sim_dt: physics step [s].
        episode_seconds: default episode length [s].
        controller: the ``[controller]`` table, unread: the controller registry reads it
            (``sim2real.controllers.registry.controller_config``, which reads a copy).
        terrains: per-terrain parameter tables, by terrain name.
        start_heading_rad, start_lean_rad: ``evaluate`` turns and leans each trial's start
            by a uniform draw in [-x, x] ([evaluate] heading_deg, lean_deg).
        start_speed: ``evaluate`` draws each trial's start speed [m/s] from this range
            ([evaluate] speed); None keeps the home keyframe's speed.
    """

    path: Path
    folder: Path
    name: str
    scene_file: Path
    model_file: Path
    root_body: str
    home_keyframe: str
    control_dt: float
    sim_dt: float
    episode_seconds: float
    controller: TomlTable
    anneal: AnnealConfig
    fitness: FitnessConfig
    init_noise_rad: float
    terrains: dict[str, dict[str, Any]] = field(default_factory=dict)
    start_heading_rad: float = 0.0
    start_lean_rad: float = 0.0
    start_speed: tuple[float, float] | None = None
    urdf: UrdfConfig | None = None
    randomize: RandomizeConfig | None = None

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.control_dt / self.sim_dt)


#: how ``[randomize] score`` turns a candidate's copies into its fitness
RANDOMIZE_SCORES = ("mean", "worst", "mean-spread")

#: actuator history sim2real keeps for command latency [s]: the longest latency a task may
#: ask for; sim/servo.py sizes the MJCF actuator history to hold it
HISTORY_S = 0.1


def steps_physics_evenly(control_dt: float, sim_dt: float) -> bool:
    """Whether the physics step ``sim_dt`` [s] divides the control period ``control_dt`` [s]
    (a whole number of physics steps, at least one, per control step)."""
    ratio = control_dt / sim_dt
    return sim_dt <= control_dt and abs(ratio - round(ratio)) <= 1e-9


def latency_fits_history(latency_steps: float, control_dt: float) -> bool:
    """Whether ``latency_steps`` control steps of ``control_dt`` [s] fit in the
    ``HISTORY_S`` of actuator history kept."""
    return latency_steps * control_dt <= HISTORY_S + 1e-12


#: the parameter groups an ``[anneal.step]`` table sets a step constant k for: those of
#: every controller's parameter space (FDC: offset, amplitude, phase, frequency; MLP:
#: weight, bias). tests/controllers/test_registry.py checks that each registered
#: controller's groups are among them.
STEP_GROUPS = ("offset", "amplitude", "phase", "frequency", "weight", "bias")


def _speed_range(table: TomlTable, key: str) -> tuple[float, float] | None:
    """An optional [low, high] range of start speeds [m/s], both >= 0."""
    if key not in table.data:
        return None
    speeds = table.pair(key)
    if speeds[0] < 0.0:
        raise ConfigError(f"{table.where(key)}: speeds are >= 0 m/s, got {list(speeds)}")
    return speeds


def load_task(
    folder: Path, check_controller: Callable[[TomlTable], object] | None = None
) -> TaskConfig:
    """Read and validate ``folder/task.toml``.

    Args:
        check_controller: validates the ``[controller]`` table where it stands in the file's
            checks, so a file with several errors reports the same one first as it always
            did (``sim2real.controllers.registry.controller_config``: it reads a copy and
            leaves ``TaskConfig.controller`` unread). None: ``[controller]`` is not checked.
    """
    path = folder / "task.toml"
    root = TomlTable(path, "", read_toml(path, "task file"))

    character = root.table("character")
    name = character.string("name")
    scene_file = folder / character.string("scene", "scene.xml")
    model_file = folder / character.string("model", f"{name}.xml")
    for key, file in (("scene", scene_file), ("model", model_file)):
        if not file.is_file():
            raise ConfigError(f"{character.where(key)}: {file} does not exist")
    root_body = character.string("root_body")
    home = character.string("home_keyframe", "home")
    character.finish()

    control = root.table("control")
    control_dt = control.number("control_dt", 0.02, positive=True)
    sim_dt = control.number("sim_dt", 0.002, positive=True)
    if not steps_physics_evenly(control_dt, sim_dt):
        raise ConfigError(
            f"{control.where('sim_dt')}: {sim_dt} s must divide control_dt = {control_dt} s"
        )
    control.finish()

    episode = root.table("episode")
    seconds = episode.number("seconds", 10.0, positive=True)
    episode.finish()

    # [controller] belongs to the controller type it names (sim2real.controllers.registry)
    controller = root.table("controller")
    if check_controller is not None:
        check_controller(controller)

    ann = root.table("anneal")
    step_table = ann.table("step")
    step = {g: step_table.number(g, 0.05, positive=True) for g in STEP_GROUPS}
    step_table.finish()
    anneal = AnnealConfig(
        t_initial=ann.number("t_initial", 1.0, positive=True),
        t_final=ann.number("t_final", 0.001, positive=True),
        rate=ann.number("rate", 0.9998, low=0.0, high=1.0, positive=True),
        moves_per_iteration=ann.integer("moves_per_iteration", 4, low=1),
        fitness_scale=ann.number("fitness_scale", 0.05, positive=True),
        step=step,
        episodes_per_candidate=ann.integer("episodes_per_candidate", 1, low=1),
        start_heading_rad=math.radians(ann.number("start_heading_deg", 0.0, low=0.0, high=180.0)),
        start_lateral_m=ann.number("start_lateral_m", 0.0, low=0.0),
        start_speed=_speed_range(ann, "start_speed"),
    )
    if anneal.rate >= 1.0:
        raise ConfigError(f"{ann.where('rate')}: must be < 1 so that T decreases")
    if anneal.t_final >= anneal.t_initial:
        raise ConfigError(f"{ann.where('t_final')}: must be below t_initial")
    ann.finish()

    fit = root.table("fitness")
    fitness = FitnessConfig(
        type=fit.string("type"),
        lateral_penalty=fit.number("lateral_penalty", 0.0, low=0.0),
        flip_penalty=fit.number("flip_penalty", 0.0, low=0.0),
        flip_up_z=fit.number("flip_up_z", 0.0, low=-1.0, high=1.0),
        fall_up_z=fit.number("fall_up_z", -1.0, low=-1.0, high=1.0),
        fall_body=fit.data.pop("fall_body", ""),
        fall_height=fit.number("fall_height", 0.0, low=0.0),
        effort_penalty=fit.number("effort_penalty", 0.0, low=0.0),
        effort_free=fit.number("effort_free", 0.0, low=0.0),
        fall_penalty=fit.number("fall_penalty", 0.0, low=0.0),
    )
    if not isinstance(fitness.fall_body, str):
        raise ConfigError(f"{fit.where('fall_body')}: expected a body name")
    fit.finish()

    ev = root.table("evaluate", required=False)
    init_noise = ev.number("init_noise_rad", 0.0, low=0.0)
    heading_deg = ev.number("heading_deg", 0.0, low=0.0, high=180.0)
    lean_deg = ev.number("lean_deg", 0.0, low=0.0, high=90.0)
    start_speed = _speed_range(ev, "speed")
    ev.finish()

    urdf = _urdf_config(root.table("urdf", required=False), model_file)
    randomize = _randomize_config(root.table("randomize", required=False), control_dt)

    terrain_table = root.table("terrain", required=False)
    terrains = {key: dict(value) for key, value in terrain_table.data.items()}
    for key, value in terrains.items():
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: [terrain.{key}] must be a table")
    terrain_table.data.clear()
    root.finish()

    return TaskConfig(
        path=path,
        folder=folder,
        name=name,
        scene_file=scene_file,
        model_file=model_file,
        root_body=root_body,
        home_keyframe=home,
        control_dt=control_dt,
        sim_dt=sim_dt,
        episode_seconds=seconds,
        controller=controller,
        anneal=anneal,
        fitness=fitness,
        init_noise_rad=init_noise,
        terrains=terrains,
        start_heading_rad=math.radians(heading_deg),
        start_lean_rad=math.radians(lean_deg),
        start_speed=start_speed,
        urdf=urdf,
        randomize=randomize,
    )


def _urdf_config(table: TomlTable, model_file: Path) -> UrdfConfig | None:
    """``[urdf]``: servo gains for a ``.urdf`` model; refused for an MJCF one."""
    if model_file.suffix.lower() != ".urdf":
        if table.data:
            raise ConfigError(
                f"{table.path}: [urdf] applies only to a .urdf model; "
                f"{model_file.name} has its actuators in the MJCF"
            )
        return None
    default = UrdfConfig()
    config = UrdfConfig(
        kp=table.number("kp", default.kp, positive=True),
        kv=table.number("kv", default.kv, low=0.0),
        force=table.number("force", default.force, positive=True),
        armature=table.number("armature", default.armature, low=0.0),
    )
    table.finish()
    return config


def _randomize_config(table: TomlTable, control_dt: float) -> RandomizeConfig | None:
    """``[randomize]``, or None when the task.toml has none."""
    if not table.data:
        return None
    default = RandomizeConfig()

    def scale(key: str) -> tuple[float, float]:
        low, high = table.pair(key, getattr(default, key))
        if low <= 0:
            raise ConfigError(f"{table.where(key)}: scales must be > 0, got {[low, high]}")
        return low, high

    latency = table.pair("latency_steps", default.latency_steps)
    if latency[0] < 0 or any(v != int(v) for v in latency):
        raise ConfigError(
            f"{table.where('latency_steps')}: expected whole control steps >= 0, "
            f"got {list(latency)}"
        )
    if not latency_fits_history(latency[1], control_dt):
        raise ConfigError(
            f"{table.where('latency_steps')}: {int(latency[1])} steps of {control_dt} s exceed "
            f"the {HISTORY_S} s of actuator history sim2real keeps"
        )
    score = table.string("score", default.score)
    if score not in RANDOMIZE_SCORES:
        raise ConfigError(
            f"{table.where('score')}: expected one of {', '.join(RANDOMIZE_SCORES)}, got {score!r}"
        )
    config = RandomizeConfig(
        copies=table.integer("copies", default.copies, low=1),
        score=score,
        mass_scale=scale("mass_scale"),
        friction_scale=scale("friction_scale"),
        kp_scale=scale("kp_scale"),
        joint_friction_scale=scale("joint_friction_scale"),
        latency_steps=(int(latency[0]), int(latency[1])),
        terrain_seeds=table.boolean("terrain_seeds", default.terrain_seeds),
        kv_scale=scale("kv_scale"),
        damping_scale=scale("damping_scale"),
        fit_sigmas=table.number("fit_sigmas", default.fit_sigmas, low=0.0),
        fit_min_spread=table.number("fit_min_spread", default.fit_min_spread, low=0.0),
        fit_min_latency_s=table.number("fit_min_latency_s", default.fit_min_latency_s, low=0.0),
        fit_copies=table.integer("fit_copies", default.fit_copies, low=1),
    )
    table.finish()
    return config
