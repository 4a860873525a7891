"""The shipped policies: made by the commands they record, and they walk or ride."""

from __future__ import annotations

import shlex
from pathlib import Path

from sim2real.characters import character_dir
from sim2real.optim import Schedule
from sim2real.policy.policy_file import load_policy
from sim2real.sim.evaluate import evaluate_policy
from sim2real.sim.scene import file_sha256
from tests.sim.conftest import HIDDEN

SHIPPED = character_dir("spider") / "policy.json"


def test_shipped_policy_records_the_default_schedule_and_its_command(spider) -> None:
    policy = load_policy(SHIPPED)
    provenance = policy.provenance
    argv = shlex.split(provenance["command"])
    assert argv[:3] == ["sim2real", "anneal", "spider"]
    assert "--seed" in argv and int(argv[argv.index("--seed") + 1]) == provenance["seed"]
    # nothing but the seed and the output folder: the task's default schedule and episode
    assert {a for a in argv[3:] if a.startswith("--")} == {"--seed", "--out"}
    cfg = spider.config.anneal
    assert provenance["schedule"] == {
        "t_initial": cfg.t_initial,
        "t_final": cfg.t_final,
        "rate": cfg.rate,
        "moves_per_iteration": cfg.moves_per_iteration,
        "fitness_scale": cfg.fitness_scale,
    }
    assert provenance["iterations"] == provenance["iterations_done"] == Schedule().n_iterations
    assert provenance["episode_seconds"] == spider.config.episode_seconds
    assert policy.model_sha256 == spider.model_sha256


def test_shipped_policy_walks_on_flat_and_rough_ground() -> None:
    flat = evaluate_policy(SHIPPED, "flat", trials=5, seed=1000).summary()
    assert flat["distance_mean_m"] >= 1.5 and flat["falls"] == 0
    rough = evaluate_policy(SHIPPED, "rough", trials=3, seed=2000).summary()
    assert rough["distance_min_m"] >= 0.5 and rough["falls"] == 0


RANDOMIZED = character_dir("spider") / "policy_randomized.json"


def test_randomized_policy_records_its_command_and_copies(spider) -> None:
    provenance = load_policy(RANDOMIZED).provenance
    argv = shlex.split(provenance["command"])
    assert argv[:3] == ["sim2real", "anneal", "spider"] and "--randomize" in argv
    assert provenance["randomize"]["copies"] == spider.config.randomize.copies
    assert provenance["randomize"]["score"] == spider.config.randomize.score
    assert provenance["iterations_done"] == provenance["iterations"]


def test_randomized_policy_keeps_its_gait_on_servos_the_model_does_not_know(tmp_path) -> None:
    hidden = tmp_path / "hidden.toml"
    hidden.write_text(HIDDEN.to_toml())  # kp x0.7, friction x2, one control step late
    nominal = evaluate_policy(RANDOMIZED, trials=2, seed=1000).summary()
    deviated = evaluate_policy(RANDOMIZED, trials=2, seed=1000, servo_params=hidden).summary()
    assert nominal["falls"] == deviated["falls"] == 0
    assert deviated["distance_mean_m"] >= 0.75 * nominal["distance_mean_m"]


RIG = character_dir("spider") / "policy_rig.json"


def test_rig_policy_records_its_fine_tune_and_walks_cooler() -> None:
    """policy_rig.json: policy.json fine-tuned with the effort term, as its command says."""
    provenance = load_policy(RIG).provenance
    argv = shlex.split(provenance["command"])
    assert argv[:3] == ["sim2real", "anneal", "spider"]
    assert argv[argv.index("--init") + 1] == "models/spider/policy.json"
    assert provenance["init_policy"]["sha256"] == file_sha256(SHIPPED)
    assert provenance["effort_penalty"] > 0 and provenance["iterations_done"] > 0
    rig = evaluate_policy(RIG, trials=2, seed=1000).summary()
    shipped = evaluate_policy(SHIPPED, trials=2, seed=1000).summary()
    assert rig["falls"] == 0
    assert rig["distance_mean_m"] >= 0.7 * shipped["distance_mean_m"]
    assert rig["effort_mean"] <= 0.32 < shipped["effort_mean"]


ADAPTIVE = character_dir("spider") / "policy_adaptive.json"


def test_adaptive_policy_records_its_optimizer_and_walks_farther(spider) -> None:
    """policy_adaptive.json: the full default schedule with --optimizer adaptive
    --step-floor 1 (issue 19), and it walks farther than policy.json."""
    provenance = load_policy(ADAPTIVE).provenance
    argv = shlex.split(provenance["command"])
    assert argv[:3] == ["sim2real", "anneal", "spider"]
    assert argv[argv.index("--optimizer") + 1] == "adaptive" == provenance["optimizer"]
    assert float(argv[argv.index("--step-floor") + 1]) == provenance["adaptation"]["min_factor"]
    assert provenance["iterations_done"] == Schedule().n_iterations
    assert provenance["schedule"]["rate"] == spider.config.anneal.rate
    adaptive = evaluate_policy(ADAPTIVE, trials=2, seed=1000).summary()
    shipped = evaluate_policy(SHIPPED, trials=2, seed=1000).summary()
    assert adaptive["falls"] == 0
    assert adaptive["distance_mean_m"] > shipped["distance_mean_m"]


BOARD = character_dir("snowboarder") / "policy.json"
BOARD_CMA = character_dir("snowboarder") / "policy_cma.json"
BOARD_50HZ = character_dir("snowboarder") / "policy_50hz.json"
BOARD_START = character_dir("snowboarder") / "policy_start.json"


def test_the_snowboarders_policy_is_the_ppo_run_it_records() -> None:
    """policy.json: a fresh 64-unit network that reads the joints and the board's
    sideslip and sink (``--observe slip:1 sink:1``), trained by `sim2real ppo
    snowboarder`: the mean of that run's networks at its checkpoints from
    ``--average-from`` to the end (policy_mean.json), and its file says which."""
    policy = load_policy(BOARD)
    provenance = policy.provenance
    argv = shlex.split(provenance["command"])
    assert argv[:3] == ["sim2real", "ppo", "snowboarder"] and "--observe-joints" in argv
    assert provenance["trainer"] == "ppo" and provenance["init"] == "snowboarder"
    settings = provenance["settings"]
    assert (
        settings["hidden"]
        == [int(argv[argv.index("--hidden") + 1])]
        == policy.hyperparameters["hidden"]
    )
    assert (
        float(argv[argv.index("--control-dt") + 1]) == policy.control_dt == settings["control_dt"]
    )
    assert settings["seed"] == int(argv[argv.index("--seed") + 1])
    assert provenance["iterations"] % settings["checkpoint_every"] == 0
    assert (
        provenance["iterations"]
        == settings["iterations"]
        == int(argv[argv.index("--iterations") + 1])
    )
    first = int(argv[argv.index("--average-from") + 1])
    assert settings["average_from"] == first
    every = settings["checkpoint_every"]
    assert provenance["mean_of_iterations"] == list(
        range(first, provenance["iterations"] + 1, every)
    )
    task = load_policy(BOARD_CMA).hyperparameters["observation_names"]
    names = policy.hyperparameters["observation_names"]
    assert names[: len(task)] == task and "L_knee" in names and "R_ankle" in names
    given = argv[argv.index("--observe") + 1 : argv.index("--control-dt")]
    observe = [[name, float(scale)] for name, scale in (item.split(":") for item in given)]
    scales = dict(zip(names, policy.hyperparameters["observation_scale"], strict=True))
    assert [name for name, _ in observe] == names[-2:] == ["slip", "sink"]
    assert observe == settings["observe"] == [[name, scales[name]] for name in names[-2:]]
    assert policy.model_sha256 == file_sha256(character_dir("snowboarder") / "snowboarder.xml")


def _refinement(policy: Path, init: Path, copies: int) -> list[str]:
    """``policy``'s command: CMA-ES from ``init`` (its file and SHA-256 recorded) on
    ``copies`` bump layouts, with the step size and generations it says."""
    provenance = load_policy(policy).provenance
    argv = shlex.split(provenance["command"])
    assert argv[:3] == ["sim2real", "anneal", "snowboarder"]
    assert argv[argv.index("--init") + 1] == f"models/snowboarder/{init.name}"
    assert argv[argv.index("--copies") + 1] == str(copies) and "--randomize" in argv
    assert provenance["init_policy"]["sha256"] == file_sha256(init)
    assert provenance["randomize"]["copies"] == copies
    assert provenance["cma"]["sigma0"] == float(argv[argv.index("--sigma0") + 1])
    assert provenance["iterations"] == int(argv[argv.index("--iterations") + 1])
    return argv


def test_the_snowboarders_cma_policies_record_the_refinements_that_made_them() -> None:
    """policy_cma.json (shipped as policy.json before): policy_50hz.json refined at 100 Hz
    (--control-dt 0.01) on 16 bump layouts; policy_50hz.json: policy_start.json refined on
    16 layouts at the task's 50 Hz; policy_start.json: the 8-layout run from scratch. Each
    records the period it runs at."""
    argv = _refinement(BOARD_CMA, BOARD_50HZ, 16)
    assert float(argv[argv.index("--control-dt") + 1]) == load_policy(BOARD_CMA).control_dt == 0.01
    assert "--control-dt" not in _refinement(BOARD_50HZ, BOARD_START, 16)
    assert load_policy(BOARD_50HZ).control_dt == load_policy(BOARD_START).control_dt == 0.02
    start = load_policy(BOARD_START).provenance
    assert "--init" not in start["command"] and start["randomize"]["copies"] == 8
