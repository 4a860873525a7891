"""The path term of PPO's reward (rl/rollouts.py ``path_reward``) and ``--speed-cap``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim2real.cli.main import main
from sim2real.policy.policy_file import load_policy
from sim2real.rl.rollouts import path_reward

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
