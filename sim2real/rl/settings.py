"""What a PPO run needs (saved in its checkpoint) and what it reports."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class PpoSettings:
    """What a run needs; saved in its checkpoint (``--resume`` reads them back).

    Attributes:
        init: the policy.json fine-tuned (an MLP policy), or a character (a bundled name
            or a model folder) whose task's network starts afresh.
        out: the run's folder.
        terrain: the ground; the simulations ride layouts 0 to ``layouts`` - 1 of it.
        layouts: simulations stepped together, one layout each.
        iterations: PPO iterations; each collects ``steps`` control steps of every simulation.
        seed: the one random generator's seed (starts, sampling, critic, minibatches).
        alive: reward [m/s] for staying up, on top of the path [m].
        speed_cap: with it [m/s], a control step's path counts up to ``speed_cap`` times
            the control period, and what it travels beyond that counts against it (the
            path reward peaks at that speed; None: the whole path counts).
        penalize: (feature, weight) pairs: each control step's reward loses weight [m/s
            per the feature's unit squared] times the feature's square times the control
            period, e.g. ``(("edge", 30.0),)``: 30 m/s at 1 rad of edge (shaping toward a
            posture; () none).
        start_speed: the training episodes' start speeds [m/s] (low, high), drawn uniformly
            (None: the task's ``[evaluate] speed``, as validation's); e.g. (2, 12), so
            that the speeds a ride reaches late are sampled as often as its early ones.
        gamma, lam: discount per control step and GAE's lambda.
        std: the sampling's initial standard deviation (of the pre-tanh outputs).
        warmup: iterations that train the critic alone, before the actor moves.
        widen: hidden units added to a one-hidden-layer network (their output weights
            start at 0: the policy is unchanged until PPO moves them).
        checkpoint_every: iterations between checkpoints and validations.
        validate_trials, validate_seed: the validation layouts (``evaluate --trials
            --seed``).
        threads: mujoco.batch worker threads (0: all CPUs); results do not depend on it.
        seconds: the training episodes' length [s] (None: the task's); validation rides
            the task's length.
        lr_actor, lr_critic, epochs, minibatch: the update's (optim/ppo.py PpoConfig).
        critic_joints: the critic also reads every joint's angle and rate.
        reward_scale: the rewards' factor [1/m] (values near 1 for the critic to fit).
        command: the command line, recorded in the policy's provenance.
        critic_hidden: the critic's hidden layer sizes.
        hidden: a fresh network's hidden layer sizes (None: the task's).
        observe_joints: a fresh network also reads each actuated joint's angle and rate.
        observe: a fresh network's further inputs, (name, scale) each: any feature the task
            offers that the network does not read already (e.g. a named sensor of the
            model, ``L_knee_force`` [N m]), divided by its scale, after the task's and the
            joints' (rl/learner.py ``check_observe``).
        loop_dofs: a fresh network's outputs drive the degrees of freedom the model's
            closed loops leave its servos (the snowboarder's legs: two for four servos),
            not each servo (rl/loop_dofs.py); its policy file is an ordinary one.
        control_dt: a fresh network's control period [s] (None: the task's).
        average_from: from the checkpoint at this iteration on, each checkpoint's network
            is added to a running mean (rl/average.py), written as DIR/policy_mean.json
            and validated beside DIR/policy.json (None: no mean).
    """

    init: str
    out: str
    terrain: str = "rough"
    layouts: int = 64
    iterations: int = 500
    steps: int = 128
    seed: int = 0
    alive: float = 8.0
    speed_cap: float | None = None
    penalize: tuple[tuple[str, float], ...] = ()
    start_speed: tuple[float, float] | None = None
    gamma: float = 0.997
    lam: float = 0.95
    std: float = 0.3
    warmup: int = 30
    widen: int = 0
    checkpoint_every: int = 25
    validate_trials: int = 40
    validate_seed: int = 20000
    threads: int = 0
    seconds: float | None = None
    lr_actor: float = 5e-4
    lr_critic: float = 1e-3
    epochs: int = 8
    minibatch: int = 1024
    critic_joints: bool = False
    reward_scale: float = 0.1
    command: str = ""
    critic_hidden: tuple[int, ...] = field(default=(64, 64))
    hidden: tuple[int, ...] | None = None
    observe_joints: bool = False
    observe: tuple[tuple[str, float], ...] = ()
    loop_dofs: bool = False
    control_dt: float | None = None
    average_from: int | None = None


@dataclass
class PpoSummary:
    """What a run did: the iteration of its last checkpoint, that checkpoint's validation
    (None on a resumed run stopped before its first), whether a stop request ended it."""

    iterations: int
    validation_distance_m: float | None
    validation_up: int | None
    stopped: bool
