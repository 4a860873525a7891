"""``sim2real ppo`` (rl/, cli/ppo.py): what a run writes, that a stopped and
resumed run ends as one never stopped, widening, and the errors a user meets."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim2real.anneal.interrupt import StopRequest
from sim2real.cli.main import main
from sim2real.policy.policy_file import load_policy
from sim2real.rl.checkpoint import read_checkpoint
from sim2real.rl.learner import widen_layers
from sim2real.rl.run import run_ppo
from sim2real.rl.settings import PpoSettings
from sim2real.sim.character import load_policy_character, policy_params
from sim2real.sim.evaluate import evaluate_policy

ROOT = Path(__file__).resolve().parents[2]
SNOWBOARDER = ROOT / "models" / "snowboarder" / "policy_cma.json"  # 13 inputs -> 4 -> 6
SMALL = dict(
    terrain="flat",
    layouts=3,
    steps=8,
    iterations=4,
    checkpoint_every=2,
    validate_trials=1,
    warmup=1,
    threads=1,
    seconds=0.05,  # 5 control steps: episodes end (truncated) inside every iteration
    minibatch=8,
    epochs=2,
)


def _settings(out: Path, **kw) -> PpoSettings:
    return PpoSettings(init=str(SNOWBOARDER), out=str(out), **{**SMALL, **kw})


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "ppo.csv", encoding="utf-8") as handle:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(handle)]


def test_a_run_writes_a_policy_that_evaluates_its_log_and_its_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "run"
    summary = run_ppo(_settings(out), say=lambda line: None)
    assert summary.iterations == 4 and not summary.stopped
    rows = _rows(out)
    assert [int(r["iteration"]) for r in rows] == [0, 2, 4]
    assert int(rows[-1]["episodes"]) > 0  # episodes ended (and were started anew)
    assert 0.0 <= float(rows[-1]["fell"]) <= 1.0
    policy = load_policy(out / "policy.json")
    assert policy.provenance["trainer"] == "ppo" and policy.provenance["iterations"] == 4
    assert "numerics" in policy.provenance
    start = load_policy(SNOWBOARDER)
    assert policy.params != start.params  # PPO moved the network
    assert policy.control_dt == start.control_dt
    e = evaluate_policy(out / "policy.json", "flat", 1, 20000)
    assert float(rows[-1]["validation_distance_m"]) == pytest.approx(e.distance[0], abs=1e-3)
    settings, state = read_checkpoint(out)
    assert settings == _settings(out) and state["iteration"] == 4


#: a fresh network whose outputs drive the snowboarder's loop (rl/loop_dofs.py)
LOOP_DOFS = dict(init="snowboarder", hidden=(3,), observe_joints=True, loop_dofs=True)


@pytest.mark.parametrize("network", [{}, LOOP_DOFS], ids=["fine-tune", "loop-dofs"])
def test_a_stopped_run_resumed_ends_as_one_never_stopped(tmp_path: Path, network) -> None:
    whole, stopped = tmp_path / "whole", tmp_path / "stopped"
    run_ppo(replace(_settings(whole), **network), say=lambda line: None)
    stop = StopRequest()

    def say(line: str) -> None:
        if line.startswith("iteration 3/"):
            stop.request(signal.SIGTERM)

    summary = run_ppo(replace(_settings(stopped), **network), stop, say=say)
    assert summary.stopped and summary.iterations == 2  # the last checkpoint stands
    assert [int(r["iteration"]) for r in _rows(stopped)] == [0, 2]
    settings, state = read_checkpoint(stopped)
    run_ppo(replace(settings, threads=2), resume=state, say=lambda line: None)
    assert _rows(stopped) == _rows(whole)
    assert load_policy(stopped / "policy.json").params == load_policy(whole / "policy.json").params


def _layers(path: Path) -> list[np.ndarray]:
    params = load_policy(path).params["layers"]
    return [np.asarray(layer[key], float) for layer in params for key in ("weight", "bias")]


def test_the_mean_of_checkpoints_is_their_networks_mean_and_leaves_the_run_as_it_was(
    tmp_path: Path,
) -> None:
    plain, averaged = tmp_path / "plain", tmp_path / "averaged"
    at_checkpoint: dict[int, list[np.ndarray]] = {}

    def keep(csv_path: Path) -> None:
        policy = csv_path.with_name("policy.json")
        at_checkpoint[load_policy(policy).provenance["iterations"]] = _layers(policy)

    run_ppo(_settings(plain), say=lambda line: None, on_checkpoint=keep)
    stop = StopRequest()

    def say(line: str) -> None:
        if line.startswith("iteration 3/"):
            stop.request(signal.SIGTERM)

    run_ppo(_settings(averaged, average_from=1), stop, say=say)  # stopped after checkpoint 2
    settings, state = read_checkpoint(averaged)
    assert settings.average_from == 1
    run_ppo(settings, resume=state, say=lambda line: None)
    for a, b in zip(_layers(averaged / "policy.json"), at_checkpoint[4], strict=True):
        np.testing.assert_array_equal(a, b)  # averaging does not change the run
    mean = averaged / "policy_mean.json"
    for got, two, four in zip(_layers(mean), at_checkpoint[2], at_checkpoint[4], strict=True):
        np.testing.assert_array_equal(got, (two + four) / 2)  # checkpoints 2 and 4, not 0
    assert load_policy(mean).provenance["mean_of_iterations"] == [2, 4]
    rows = _rows(averaged)
    assert [r["mean_of"] for r in rows] == ["", "1", "2"]
    e = evaluate_policy(mean, "flat", 1, 20000)
    assert float(rows[-1]["mean_validation_distance_m"]) == pytest.approx(e.distance[0], abs=1e-3)
    assert not (plain / "policy_mean.json").exists()


def test_widening_keeps_the_policy_and_the_file_records_its_layers(tmp_path: Path) -> None:
    start = load_policy(SNOWBOARDER)
    layers = [(np.asarray(x["weight"]), np.asarray(x["bias"])) for x in start.params["layers"]]
    wide = widen_layers(layers, 3, np.random.default_rng(0), 1.0)
    assert wide[0][0].shape == (7, 13) and wide[1][0].shape == (6, 7)
    x = np.random.default_rng(1).normal(size=(5, 13))

    def out(ls):
        h = np.tanh(x @ ls[0][0].T + ls[0][1])
        return np.tanh(h @ ls[1][0].T + ls[1][1])

    np.testing.assert_allclose(out(wide), out(layers), atol=0, rtol=0)
    with pytest.raises(Exception, match="one hidden layer"):
        widen_layers([*layers, layers[-1]], 2, np.random.default_rng(0), 1.0)
    run_ppo(_settings(tmp_path / "wide", widen=3, iterations=2, critic_joints=True), say=print)
    policy = load_policy(tmp_path / "wide" / "policy.json")
    assert policy.hyperparameters["hidden"] == [7]
    character = load_policy_character(policy, "flat", 0)  # a policy's hidden is its own
    assert policy_params(character, policy, "wide").size == 13 * 7 + 7 + 7 * 6 + 6


def test_a_fresh_network_reads_the_joints_and_its_policy_runs_on_the_bundled_task(
    tmp_path: Path,
) -> None:
    out = tmp_path / "fresh"
    settings = _settings(
        out, hidden=(5,), observe_joints=True, control_dt=0.01, iterations=2, seed=4
    )
    run_ppo(replace(settings, init="snowboarder"), say=lambda line: None)
    policy = load_policy(out / "policy.json")
    names = policy.hyperparameters["observation_names"]
    task = load_policy(SNOWBOARDER).hyperparameters["observation_names"]
    assert names[: len(task)] == task  # the task's inputs first, then the joints not in them
    assert names[len(task) :] == [
        "hip_bend", "hip_twist", "hip_twist_rate", "L_knee", "L_knee_rate",
        "R_knee", "R_knee_rate", "L_ankle", "R_ankle",
    ]  # fmt: skip
    scale = policy.hyperparameters["observation_scale"]
    assert scale[len(task) : len(task) + 3] == [0.6, 0.6, 5.0]  # half ranges [rad], 5 rad/s
    assert policy.hyperparameters["hidden"] == [5] and policy.control_dt == 0.01
    assert policy.provenance["init"] == "snowboarder"
    # its inputs and layers are the policy's own: it runs on the bundled task.toml
    character = load_policy_character(policy, "flat", 0)
    assert character.controller.observation_names == tuple(names)
    assert policy_params(character, policy, "fresh").size == 22 * 5 + 5 + 5 * 6 + 6
    assert evaluate_policy(out / "policy.json", "flat", 1, 20000).time[0] > 0
    again = tmp_path / "again"
    run_ppo(replace(settings, init="snowboarder", out=str(again)), say=lambda line: None)
    assert load_policy(again / "policy.json").params == policy.params  # the seed draws it
    resumed, _ = read_checkpoint(out)
    assert resumed.hidden == (5,) and resumed.observe_joints and resumed.control_dt == 0.01


def _cli(*args: str) -> int:
    return main(["ppo", *args])


def test_bad_input_exits_2_naming_what_to_do(tmp_path: Path, capsys) -> None:
    assert _cli("--out", str(tmp_path / "a")) == 2
    assert "name the policy" in capsys.readouterr().err
    assert _cli(str(tmp_path / "missing.json"), "--out", str(tmp_path / "b")) == 2
    assert "no such policy file" in capsys.readouterr().err
    spider = ROOT / "models" / "spider" / "policy.json"
    assert _cli(str(spider), "--out", str(tmp_path / "c"), "--terrain", "flat") == 2
    assert "trains MLP policies" in capsys.readouterr().err
    assert _cli("spider", "--out", str(tmp_path / "c2"), "--terrain", "flat") == 2
    assert "trains MLP networks" in capsys.readouterr().err  # the spider's task is an FDC
    assert _cli("dragon", "--out", str(tmp_path / "c3")) == 2
    assert "unknown character 'dragon'" in capsys.readouterr().err
    assert _cli(str(SNOWBOARDER), "--out", str(tmp_path / "c4"), "--hidden", "8") == 2
    assert "--hidden shape a fresh network" in capsys.readouterr().err
    assert _cli("--resume", str(tmp_path / "nothing")) == 2
    assert "no checkpoint.npz" in capsys.readouterr().err
    assert _cli(str(SNOWBOARDER), "--out", str(tmp_path / "d"), "--terrain", "moon") == 2
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / "checkpoint.json").write_text("{}")
    assert _cli(str(SNOWBOARDER), "--out", str(tmp_path / "e")) == 2
    assert "--resume" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        _cli(str(SNOWBOARDER), "--out", str(tmp_path / "f"), "--gamma", "1.5")
    assert exc.value.code == 2


def test_resume_goes_on_in_its_own_folder_and_refuses_what_it_cannot_honour(
    tmp_path: Path, capsys
) -> None:
    first = tmp_path / "first"
    flags = ["--terrain", "flat", "--layouts", "2", "--steps", "4", "--iterations", "2"]
    flags += ["--checkpoint-every", "2", "--validate-trials", "1", "--warmup", "1", "--quiet"]
    flags += ["--threads", "1", "--episode-seconds", "0.03"]
    assert _cli(str(SNOWBOARDER), "--out", str(first), *flags) == 0
    moved = tmp_path / "moved"
    first.rename(moved)  # a run folder copied or moved elsewhere goes on where it is
    capsys.readouterr()
    assert _cli("--resume", str(moved), "--quiet") == 2  # done: nothing to go on with
    assert "--iterations with more than 2" in capsys.readouterr().err
    assert _cli("--resume", str(moved), "--seed", "3", "--iterations", "4") == 2
    assert "drop --seed" in capsys.readouterr().err
    assert _cli("--resume", str(moved), "--iterations", "4", "--quiet") == 0
    assert [int(r["iteration"]) for r in _rows(moved)] == [0, 2, 4]
    assert not first.exists()
    assert load_policy(moved / "policy.json").provenance["iterations"] == 4
    assert (moved / "ppo.png").stat().st_size > 10_000  # the CLI's plot of ppo.csv
    (moved / "checkpoint.npz").write_bytes(b"not a zip")
    assert _cli("--resume", str(moved), "--iterations", "6") == 2
    assert "not a whole checkpoint" in capsys.readouterr().err


@pytest.mark.slow
def test_sigint_keeps_the_last_checkpoint_and_exits_130(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "sim2real", "ppo", str(SNOWBOARDER), "--out", str(out)]
    flags = [
        "--terrain",
        "flat",
        "--layouts",
        "2",
        "--steps",
        "8",
        "--iterations",
        "100000",
        "--checkpoint-every",
        "1000",
        "--validate-trials",
        "1",
        "--threads",
        "1",
    ]
    proc = subprocess.Popen(
        [*cmd, *flags], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "checkpoint.json").is_file() and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1]
            time.sleep(0.05)
        time.sleep(0.5)  # into the iterations
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr
    assert "checkpoint of iteration 0 stands" in stdout
    assert json.loads((out / "checkpoint.json").read_text())["iteration"] == 0
    assert load_policy(out / "policy.json").provenance["iterations"] == 0


def test_a_fresh_network_reads_the_features_observe_names(tmp_path: Path, capsys) -> None:
    out = tmp_path / "torques"
    observe = (("L_knee_force", 400.0), ("R_knee_force", 400.0))
    settings = _settings(out, hidden=(3,), observe=observe, iterations=2, seed=4)
    run_ppo(replace(settings, init="snowboarder"), say=lambda line: None)
    policy = load_policy(out / "policy.json")
    task = load_policy(SNOWBOARDER).hyperparameters["observation_names"]
    assert policy.hyperparameters["observation_names"] == [*task, "L_knee_force", "R_knee_force"]
    assert policy.hyperparameters["observation_scale"][-2:] == [400.0, 400.0]
    assert read_checkpoint(out)[0].observe == observe
    assert evaluate_policy(out / "policy.json", "flat", 1, 20000).time[0] > 0
    fresh = ["snowboarder", "--terrain", "flat", "--iterations", "1", "--quiet"]
    assert _cli(*fresh, "--out", str(tmp_path / "b1"), "--observe", "L_knee_force") == 2
    assert "give NAME:SCALE" in capsys.readouterr().err
    assert _cli(*fresh, "--out", str(tmp_path / "b2"), "--observe", "L_knee_force:0") == 2
    assert "positive SCALE" in capsys.readouterr().err
    assert _cli(*fresh, "--out", str(tmp_path / "b3"), "--observe", "knee_load:400") == 2
    err = capsys.readouterr().err
    assert "--observe knee_load: not a feature" in err and "R_ankle_force" in err  # offered
    for twice in (["speed:10"], ["L_knee_force:400", "L_knee_force:100"]):
        assert _cli(*fresh, "--out", str(tmp_path / "b5"), "--observe", *twice) == 2
        assert "reads it already" in capsys.readouterr().err
    given = ["--out", str(tmp_path / "b6"), "--observe-joints", "--observe", "L_knee:0.3"]
    assert _cli(*fresh, *given) == 2
    assert "--observe L_knee: the network reads it already" in capsys.readouterr().err
    given = ["--out", str(tmp_path / "b4"), "--observe", "L_knee_force:400"]
    assert _cli(str(SNOWBOARDER), *given) == 2
    assert "--observe shape a fresh network" in capsys.readouterr().err
    assert main(["ppo", "--resume", str(out), "--observe", "L_ankle_force:400"]) == 2
    assert "drop --observe" in capsys.readouterr().err


def test_observe_given_twice_adds_both_and_abbreviated_flags_are_refused(capsys) -> None:
    from sim2real.cli.main import build_parser

    args = build_parser().parse_args(
        ["ppo", "snowboarder", "--observe", "L_knee_force:400", "--observe", "R_knee_force:400"]
    )
    assert args.observe == ["L_knee_force:400", "R_knee_force:400"]
    with pytest.raises(SystemExit) as exc:  # a resume must see the flags it refuses
        build_parser().parse_args(["ppo", "--resume", "runs/x", "--start", "1", "2"])
    assert exc.value.code == 2


def test_a_checkpoint_from_before_the_start_speed_and_observe_settings_loads(
    tmp_path: Path,
) -> None:
    out = tmp_path / "old"
    run_ppo(_settings(out, iterations=2), say=lambda line: None)
    path = out / "checkpoint.npz"
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    state = json.loads(str(arrays["state"]))
    del state["settings"]["start_speed"], state["settings"]["observe"]
    arrays["state"] = np.array(json.dumps(state))
    np.savez(path, **arrays)
    settings, _ = read_checkpoint(out)
    assert settings.start_speed is None and settings.observe == ()
