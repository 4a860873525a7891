"""What PPO's training rides are rewarded for and start from: the path term of the reward
(rl/rollouts.py ``path_reward``), ``--speed-cap``, ``--penalize`` and ``--start-speed``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim2real.cli.main import main
from sim2real.envs.setup import draw_start
from sim2real.policy.policy_file import load_policy
from sim2real.rl.rollouts import path_reward, posture_penalty
from sim2real.sim.character import load_character

ROOT = Path(__file__).resolve().parents[2]
SNOWBOARDER = ROOT / "models" / "snowboarder" / "policy_cma.json"


def test_without_a_cap_the_whole_path_counts() -> None:
    step = np.array([0.0, 0.03, 0.12])
    assert np.array_equal(path_reward(step, 0.01, None), step)


def test_the_capped_path_peaks_at_the_cap_and_falls_off_beyond_it() -> None:
    dt, cap = 0.01, 5.0  # 5 m/s: 0.05 m a control step
    speeds = np.array([0.0, 2.0, 5.0, 7.0, 10.0, 12.0])  # [m/s]
    got = path_reward(speeds * dt, dt, cap)
    np.testing.assert_allclose(got, [0.0, 0.02, 0.05, 0.03, 0.0, -0.02], atol=1e-15)
    assert np.argmax(got) == 2


def _run(out: Path, *extra: str) -> int:
    flags = ["--terrain", "flat", "--layouts", "2", "--steps", "4", "--iterations", "2"]
    flags += ["--checkpoint-every", "2", "--validate-trials", "1", "--warmup", "0", "--quiet"]
    flags += ["--threads", "1", "--episode-seconds", "0.03", "--seed", "1"]
    return main(["ppo", str(SNOWBOARDER), "--out", str(out), *flags, *extra])


def test_a_capped_run_records_its_cap_and_learns_from_other_rewards(tmp_path: Path, capsys) -> None:
    assert _run(tmp_path / "plain") == 0
    assert _run(tmp_path / "capped", "--speed-cap", "0.5") == 0  # below the start's speed
    plain = load_policy(tmp_path / "plain" / "policy.json")
    capped = load_policy(tmp_path / "capped" / "policy.json")
    assert plain.provenance["settings"]["speed_cap"] is None
    assert capped.provenance["settings"]["speed_cap"] == 0.5
    assert capped.params != plain.params  # the same run but its rewards
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        _run(tmp_path / "bad", "--speed-cap", "-1")
    assert exc.value.code == 2
    assert main(["ppo", "--resume", str(tmp_path / "capped"), "--speed-cap", "3"]) == 2
    assert "drop --speed-cap" in capsys.readouterr().err


def test_a_start_speed_range_replaces_only_the_tasks_start_speeds() -> None:
    board = load_character("snowboarder")
    assert board.config.start_speed == (2.0, 4.0)  # the task's [evaluate] speed
    noise, task = draw_start(board, np.random.default_rng(3), 200)
    noise_fast, fast = draw_start(board, np.random.default_rng(3), 200, (8.0, 12.0))
    assert task.speed.min() >= 2.0 and task.speed.max() <= 4.0
    assert fast.speed.min() >= 8.0 and fast.speed.max() <= 12.0
    assert fast.speed.max() - fast.speed.min() > 3.0  # drawn across the range
    np.testing.assert_array_equal(noise_fast, noise)  # the other draws are the task's
    np.testing.assert_array_equal(fast.yaw, task.yaw)


def test_a_run_records_its_start_speeds_and_resumes_with_them(tmp_path: Path, capsys) -> None:
    assert _run(tmp_path / "plain") == 0
    assert _run(tmp_path / "fast", "--start-speed", "6", "8") == 0
    plain = load_policy(tmp_path / "plain" / "policy.json")
    fast = load_policy(tmp_path / "fast" / "policy.json")
    assert plain.provenance["settings"]["start_speed"] is None
    assert fast.provenance["settings"]["start_speed"] == [6.0, 8.0]
    assert fast.params != plain.params  # the same run but its starts
    assert main(["ppo", "--resume", str(tmp_path / "fast"), "--iterations", "4", "--quiet"]) == 0
    resumed = load_policy(tmp_path / "fast" / "policy.json")
    assert resumed.provenance["settings"]["start_speed"] == [6.0, 8.0]
    capsys.readouterr()
    assert _run(tmp_path / "backwards", "--start-speed", "8", "6") == 2
    assert "LOW is above HIGH" in capsys.readouterr().err
    assert main(["ppo", "--resume", str(tmp_path / "fast"), "--start-speed", "1", "2"]) == 2
    assert "drop --start-speed" in capsys.readouterr().err


def test_the_posture_penalty_is_each_features_square_times_its_weight_and_period() -> None:
    features = np.array([[0.1, 0.02], [0.0, 0.0], [np.nan, 0.1]])  # edge [rad], across [m]
    weights = np.array([30.0, 300.0])  # [m/s per rad^2], [m/s per m^2]
    got = posture_penalty(features, weights, 0.01)
    np.testing.assert_allclose(got, [(30 * 0.01 + 300 * 4e-4) * 0.01, 0.0, 300 * 0.01 * 0.01])


def test_a_penalized_run_records_its_weights_and_refuses_bad_ones(tmp_path: Path, capsys) -> None:
    assert _run(tmp_path / "plain") == 0
    assert _run(tmp_path / "flat", "--penalize", "edge:1000", "--penalize", "pitch:1000") == 0
    plain = load_policy(tmp_path / "plain" / "policy.json")
    flat = load_policy(tmp_path / "flat" / "policy.json")
    assert plain.provenance["settings"]["penalize"] == []
    assert flat.provenance["settings"]["penalize"] == [["edge", 1000.0], ["pitch", 1000.0]]
    assert flat.params != plain.params  # the same run but its rewards
    capsys.readouterr()
    assert _run(tmp_path / "b1", "--penalize", "edge") == 2
    assert "give NAME:WEIGHT with a positive WEIGHT" in capsys.readouterr().err
    assert _run(tmp_path / "b2", "--penalize", "wobble:3") == 2
    assert "unknown observation(s) wobble" in capsys.readouterr().err
    assert main(["ppo", "--resume", str(tmp_path / "flat"), "--penalize", "edge:1"]) == 2
    assert "drop --penalize" in capsys.readouterr().err
