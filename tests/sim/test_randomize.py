"""Domain randomization: per-simulation copies of the model, drawn once per run."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim2real.characters import character_dir
from sim2real.cli import main
from sim2real.config import load_task
from sim2real.errors import ConfigError
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import load_character, make_runner, policy_params
from sim2real.sim.randomize import draw_variants, randomized_fields


@pytest.fixture(scope="module")
def gait(spider) -> np.ndarray:
    return policy_params(spider, load_policy(character_dir("spider") / "policy.json"), "policy")


def test_each_simulation_runs_its_own_copy(spider, gait) -> None:
    """Copy k through Batch.expand == the model with copy k's values written by hand."""
    variants = draw_variants(spider.config.randomize, 5, spider.config.control_dt)
    runner = make_runner(spider, variants.copies, 2)
    runner.randomize(variants)
    batched = runner.run(np.repeat(gait[None], variants.copies, axis=0), 2.0).score.distance
    for k in range(variants.copies):
        alone = load_character("spider")
        model = alone.scene.model
        for name, values in randomized_fields(model, variants, np.array([k])).items():
            getattr(model, name)[:] = values[0]
        mujoco.mj_setConst(model, mujoco.MjData(model))
        one = make_runner(alone, 1, 1).run(gait[None], 2.0).score.distance[0]
        assert batched[k] == one
    nominal = make_runner(load_character("spider"), 1, 1).run(gait[None], 2.0).score.distance[0]
    assert batched[0] == nominal  # copy 0 is the nominal model
    assert len(set(batched.tolist())) == variants.copies  # the copies differ


def test_the_copies_come_from_the_seed_within_their_ranges(spider) -> None:
    config = spider.config.randomize
    a = draw_variants(config, 3, 0.02)
    b = draw_variants(config, 3, 0.02)
    c = draw_variants(config, 4, 0.02)
    assert a.summary() == b.summary() and a.summary() != c.summary()
    assert a.kp[0] == a.mass[0] == a.friction[0] == a.joint_friction[0] == 1.0
    assert a.latency_s[0] == 0.0
    low, high = config.kp_scale
    assert np.all((a.kp[1:] >= low) & (a.kp[1:] <= high))
    steps = a.latency_s / 0.02
    assert np.allclose(steps, np.round(steps)) and steps.max() <= config.latency_steps[1]


def test_a_few_copies_still_span_every_range(spider) -> None:
    """Stratified draws: with m randomized copies, each m-th of a range holds one copy."""
    config = spider.config.randomize
    for seed in range(5):
        variants = draw_variants(config, seed, 0.02)
        m = variants.copies - 1
        for values, (low, high) in [
            (variants.kp, config.kp_scale),
            (variants.mass, config.mass_scale),
            (variants.joint_friction, config.joint_friction_scale),
        ]:
            parts = np.floor((values[1:] - low) / (high - low) * m)
            assert sorted(parts.tolist()) == list(range(m))
        low, high = config.latency_steps
        steps = np.round(variants.latency_s[1:] / 0.02).astype(int)
        counts = np.bincount(steps - low, minlength=high - low + 1)  # as evenly as m allows
        assert len(counts) == high - low + 1 and counts.max() - counts.min() <= 1


def test_worst_and_spread_scores_of_the_copies(spider, gait) -> None:
    from dataclasses import replace

    from sim2real.anneal.engines import LocalEngine

    def engine(score: str) -> LocalEngine:
        randomize = replace(spider.config.randomize, score=score)
        character = replace(spider, config=replace(spider.config, randomize=randomize))
        return LocalEngine(character, 1, 2.0, seed=3, threads=1, randomize=True)

    mean, worst, spread = engine("mean"), engine("worst"), engine("mean-spread")
    copies = spider.config.randomize.copies
    per_copy = mean.runner.run(np.repeat(gait[None], copies, axis=0), 2.0).score.fitness
    assert mean.evaluate(gait[None])[0][0] == pytest.approx(per_copy.mean())
    assert worst.evaluate(gait[None])[0][0] == per_copy.min() < per_copy.mean()
    expected = per_copy.mean() - (per_copy.max() - per_copy.min())
    assert spread.evaluate(gait[None])[0][0] == pytest.approx(expected)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("kp_scale = [0.0, 1.0]", "scales must be > 0"),
        ("latency_steps = [0, 9]", "actuator history"),
        ("latency_steps = [0.5, 1]", "whole control steps"),
        ("copies = 0", "copies"),
        ('score = "median"', "mean, worst, mean-spread"),
        ("kp = [0.5, 1.0]", "unknown key"),
    ],
)
def test_bad_randomize_tables_name_the_key(spider_copy: Path, table, message) -> None:
    task = spider_copy / "task.toml"
    text = task.read_text()
    head, _, _ = text.partition("[randomize]")
    task.write_text(head + "[randomize]\n" + table + "\n")
    with pytest.raises(ConfigError, match=message):
        load_task(spider_copy)


def test_randomize_needs_a_randomize_table(tmp_path: Path, capsys) -> None:
    code = main(
        ["anneal", "cyclist", "--randomize", "--iterations", "2", "--out", str(tmp_path / "r")]
    )
    assert code == 2
    assert "[randomize]" in capsys.readouterr().err


def test_a_randomized_run_records_its_copies(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["anneal", "spider", "--iterations", "6", "--episode-seconds", "1", "--quiet"]
    assert main([*args, "--randomize", "--out", str(out)]) == 0
    plain = tmp_path / "plain"
    assert main([*args, "--out", str(plain)]) == 0
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    copies = load_task(character_dir("spider")).randomize.copies
    assert provenance["randomize"]["copies"] == copies
    assert len(provenance["randomize"]["variants"]["kp"]) == copies
    assert "randomize" not in json.loads((plain / "policy.json").read_text())["provenance"]
    randomized = (out / "anneal.csv").read_text().splitlines()[1]
    assert randomized != (plain / "anneal.csv").read_text().splitlines()[1]


def test_kv_and_damping_draws_come_after_the_others(spider) -> None:
    """Adding kv and damping ranges leaves every other draw of a seed as it was."""
    from dataclasses import replace

    config = replace(spider.config.randomize, kv_scale=(1.0, 1.0), damping_scale=(1.0, 1.0))
    before = draw_variants(config, 7, 0.02)
    wider = draw_variants(replace(config, kv_scale=(0.5, 1.5), damping_scale=(0.8, 1.4)), 7, 0.02)
    for key in ("mass", "friction", "kp", "joint_friction", "latency_s"):
        assert np.array_equal(getattr(before, key), getattr(wider, key))
    assert np.all(before.kv == 1.0) and np.all(before.damping == 1.0)
    assert wider.kv[0] == 1.0 and wider.damping[0] == 1.0  # copy 0 stays nominal
    assert np.all((wider.kv[1:] >= 0.5) & (wider.kv[1:] <= 1.5))
    assert np.all((wider.damping[1:] >= 0.8) & (wider.damping[1:] <= 1.4))


def test_kv_and_damping_copies_reach_the_model(spider) -> None:
    from dataclasses import replace

    config = replace(spider.config.randomize, kv_scale=(1.5, 1.5), damping_scale=(0.5, 0.5))
    variants = draw_variants(config, 1, 0.02)
    model = spider.scene.model
    fields = randomized_fields(model, variants, np.array([0, 1]))
    dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
    assert np.allclose(fields["actuator_biasprm"][1, :, 2], 1.5 * model.actuator_biasprm[:, 2])
    assert np.allclose(fields["dof_damping"][1, dofs], 0.5 * model.dof_damping[dofs])
    assert np.array_equal(fields["dof_damping"][0], model.dof_damping)


def test_around_fit_spreads_by_the_uncertainty() -> None:
    from types import SimpleNamespace

    from sim2real.config import RandomizeConfig
    from sim2real.sim.randomize import around_fit
    from sim2real.sim.servo import ServoDeviation

    fit = ServoDeviation(
        kp_scale=0.8, kv_scale=1.5, damping_scale=1.4, friction_scale=3.0, latency_s=0.03
    )
    unc = SimpleNamespace(
        kp_scale=0.04, kv_scale=0.3, damping_scale=0.01, friction_scale=0.6, latency_s=0.002
    )
    config = around_fit(
        RandomizeConfig(copies=6, fit_sigmas=2.0, fit_min_spread=0.1, fit_copies=4), fit, unc
    )
    assert config.copies == 4
    assert config.kp_scale == pytest.approx((0.9, 1.1))  # 2 * 0.04 / 0.8 = 0.1
    assert config.kv_scale == pytest.approx((0.6, 1.4))  # 2 * 0.3 / 1.5 = 0.4
    assert config.damping_scale == pytest.approx((0.9, 1.1))  # at least fit_min_spread
    assert config.joint_friction_scale == pytest.approx((0.6, 1.4))
    assert config.latency_s == pytest.approx((-0.01, 0.01))  # at least fit_min_latency_s
    variants = draw_variants(config, 0, 0.02)
    assert variants.latency_s[0] == 0.0
    assert np.all(np.abs(variants.latency_s) <= 0.01 + 1e-12)
    assert np.any(variants.latency_s < 0)  # earlier than the fit, too


def test_copies_replaces_the_tasks_count_and_needs_randomize(tmp_path: Path, capsys) -> None:
    args = ["anneal", "spider", "--iterations", "1", "--episode-seconds", "0.5", "--quiet"]
    out = tmp_path / "run"
    assert main([*args, "--randomize", "--copies", "3", "--out", str(out)]) == 0
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    assert provenance["randomize"]["copies"] == 3
    assert len(provenance["randomize"]["variants"]["kp"]) == 3
    assert "--copies 3" in provenance["command"]
    assert main([*args, "--copies", "3", "--out", str(tmp_path / "plain")]) == 2
    assert "add --randomize" in capsys.readouterr().err
    cyclist = tmp_path / "cyclist"
    no_table = ["anneal", "cyclist", "--randomize", "--copies", "2", *args[2:]]
    assert main([*no_table, "--out", str(cyclist)]) == 2
    assert "has no [randomize] section to take copies from" in capsys.readouterr().err
    assert not cyclist.exists()
