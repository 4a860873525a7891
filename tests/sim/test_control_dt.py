"""A policy's control period: ``anneal --control-dt`` trains at another rate than the
task.toml's, the policy records it, and every tool runs the policy at its own rate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sim2real.cli import main
from sim2real.errors import ConfigError, PolicyMismatchError
from sim2real.policy.policy_file import load_policy, save_policy
from sim2real.sim.character import (
    load_character,
    load_policy_character,
    make_policy,
    policy_params,
    with_control_dt,
)


def test_with_control_dt_replaces_a_multiple_of_sim_dt_and_refuses_others() -> None:
    config = load_character("cyclist").config
    assert config.control_dt == 0.02 and config.sim_dt == 0.002
    faster = with_control_dt(config, 0.01)
    assert faster.control_dt == 0.01 and faster.n_substeps == 5
    with pytest.raises(ConfigError, match=r"--control-dt 0\.003 s: .*sim_dt = 0\.002 s"):
        with_control_dt(config, 0.003, "--control-dt")
    with pytest.raises(ConfigError, match="sim_dt"):
        with_control_dt(config, 0.001)


def test_the_randomize_latency_must_still_fit_the_history() -> None:
    spider = load_character("spider").config  # [randomize] latency_steps up to 3, 0.1 s kept
    assert with_control_dt(spider, 0.03).control_dt == 0.03
    with pytest.raises(ConfigError, match=r"latency_steps \(up to 3\)"):
        with_control_dt(spider, 0.04)


def test_a_policy_runs_at_its_own_control_period(tmp_path: Path) -> None:
    fast = load_character("cyclist", control_dt=0.01)
    params = fast.controller.initial_params(np.random.default_rng(0))
    path = tmp_path / "policy.json"
    save_policy(make_policy(fast, params, {"command": "test"}), path)
    policy = load_policy(path)
    assert policy.control_dt == 0.01
    runs_on = load_policy_character(policy, source=path)
    assert runs_on.config.control_dt == 0.01  # the task.toml says 0.02
    assert (policy_params(runs_on, policy, path) == params).all()
    with pytest.raises(PolicyMismatchError, match=r"control_dt 0\.01 s; the task uses 0\.02"):
        policy_params(load_character("cyclist"), policy, path)
    # anneal --init: a policy made at another rate is a start for this one
    assert (policy_params(load_character("cyclist"), policy, path, True) == params).all()


def test_anneal_control_dt_trains_at_that_rate_and_checks_it_first(tmp_path: Path, capsys) -> None:
    args = ["anneal", "cyclist", "--iterations", "1", "--episode-seconds", "0.5", "--quiet"]
    out = tmp_path / "run"
    assert main([*args, "--control-dt", "0.01", "--out", str(out)]) == 0
    policy = json.loads((out / "policy.json").read_text())
    assert policy["control_dt"] == 0.01
    assert "--control-dt 0.01" in policy["provenance"]["command"]
    bad = tmp_path / "bad"
    assert main([*args, "--control-dt", "0.003", "--out", str(bad)]) == 2
    assert "--control-dt 0.003 s" in capsys.readouterr().err
    assert not bad.exists()
