"""sysid: the replay reproduces a log made with known servo parameters, and the fit finds them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim2real.cli import main
from sim2real.errors import ConfigError
from sim2real.sim.character import load_character
from sim2real.sim.servo import ServoDeviation, load_servo_params, load_servo_uncertainty
from sim2real.sysid import FIT_KEYS, Replay, fit, load_telemetry
from sim2real.sysid.refine import (
    SCALE_KEYS,
    SSR_TOLERANCE,
    TOLERANCE_STEPS,
    _jacobians,
    refine,
)
from sim2real.sysid.replay import READ_SIGMA_RAD, TIMING_SIGMA_S
from tests.sim.conftest import HIDDEN, SETTLE_S
from tests.sysid.conftest import KV_RIG


def test_the_replay_reproduces_the_servos_that_made_the_log(hidden_log: Path) -> None:
    telemetry = load_telemetry(hidden_log)
    replay = Replay(load_character("spider"), telemetry, 2, settle_s=SETTLE_S)
    nominal, truth = replay.rmse([ServoDeviation(), HIDDEN])
    assert truth < 1e-9  # the same physics, the same ticks
    assert math.degrees(nominal) > 1.0


def test_the_fit_recovers_the_hidden_parameters(hidden_log: Path) -> None:
    """kp and latency come back within 15 % from 3 s of gait, and the RMSE falls by > 90 %.

    Damping and friction trade off along a shallow valley in 3 s of data; the 20 s
    dry-run on the virtual chain that README.md reports pins them within 15 %.
    """
    telemetry = load_telemetry(hidden_log)
    replay = Replay(load_character("spider"), telemetry, 8, settle_s=SETTLE_S)
    result = fit(replay, iterations=200, seed=0, refinement=0)
    got = result.fitted
    assert got.kp_scale == pytest.approx(0.7, rel=0.15)
    assert got.latency_s == pytest.approx(0.02, rel=0.15)
    assert result.rmse_after < 0.1 * result.rmse_before
    # what it reports: the plain RMSE (the fit minimises the timing-weighted one)
    assert replay.rmse([got], weighted=False)[0] == pytest.approx(result.rmse_after)


def test_the_residuals_weigh_slow_joints_more_than_fast_ones(hidden_log: Path) -> None:
    """A reading's error from an unknown sample instant grows with the joint's speed, so
    a residual weighs 1 / (sigma_0² + (v sigma_t)²), scaled to a mean of 1."""
    telemetry = load_telemetry(hidden_log)
    replay = Replay(load_character("spider"), telemetry, 2, settle_s=SETTLE_S)
    weights = replay.sqrt_weights**2
    speed = np.abs(np.gradient(telemetry.positions, telemetry.t, axis=0))[replay.valid]
    assert weights.shape == speed.shape and weights.mean() == pytest.approx(1.0)
    slow, fast = speed < np.quantile(speed, 0.2), speed > np.quantile(speed, 0.8)
    assert weights[slow].mean() > 2.0 * weights[fast].mean()
    ratio = weights.ravel()[0] / weights.ravel()[1]
    variance = READ_SIGMA_RAD**2 + (speed.ravel()[:2] * TIMING_SIGMA_S) ** 2
    assert ratio == pytest.approx(variance[1] / variance[0])
    plain = Replay(load_character("spider"), telemetry, 2, settle_s=SETTLE_S, timing_s=0.0)
    assert np.all(plain.sqrt_weights == 1.0)
    nominal = ServoDeviation()
    errors = replay.errors([nominal], weighted=False)
    assert np.allclose(replay.errors([nominal]), errors * replay.sqrt_weights)
    assert replay.rmse([nominal], weighted=False)[0] == pytest.approx(math.sqrt(np.mean(errors**2)))


def test_the_refinement_recovers_kv_and_an_uncertainty_that_covers_the_truth(
    kv_log: Path,
) -> None:
    """From nominal kv, damping and friction, least squares finds KV_RIG's servos
    (2 s of gait, 2 ms of unlogged bus jitter), and each value ± its uncertainty holds
    the truth, without being vacuous."""
    replay = Replay(load_character("spider"), load_telemetry(kv_log), 8, settle_s=SETTLE_S)
    refined = refine(replay, ServoDeviation(kp_scale=0.9, latency_s=0.012), iterations=4)
    got, width = refined.deviation, refined.uncertainty
    assert got.kv_scale == pytest.approx(KV_RIG.kv_scale, rel=0.05)
    assert got.kp_scale == pytest.approx(KV_RIG.kp_scale, rel=0.05)
    assert got.damping_scale == pytest.approx(KV_RIG.damping_scale, rel=0.1)
    assert got.latency_s == pytest.approx(KV_RIG.latency_s, abs=replay.dt / 2)
    for key in FIT_KEYS:
        truth, value, half = getattr(KV_RIG, key), getattr(got, key), getattr(width, key)
        assert abs(value - truth) <= half, key
        assert half <= (truth if key == "friction_scale" else 0.2 * truth), key
    assert width.latency_s >= replay.dt  # latency is whole physics steps
    assert refined.rmse < 0.1 * replay.rmse([ServoDeviation()])[0]
    # no half-width below the shift that raises the refitted SSR by SSR_TOLERANCE
    theta = np.log([getattr(got, key) for key in SCALE_KEYS])
    ((r, jac),) = _jacobians(replay, [(theta, got.latency_s)], steps=TOLERANCE_STEPS)
    floor_ln = np.sqrt(SSR_TOLERANCE * float(r @ r) * np.diag(np.linalg.pinv(jac.T @ jac)))
    for k, key in enumerate(SCALE_KEYS):
        floor = getattr(got, key) * (math.exp(floor_ln[k]) - 1.0)
        assert getattr(width, key) >= floor * (1 - 1e-9) and floor > 0.0, key


def test_a_log_without_the_timing_columns_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "old.csv"
    path.write_text("t_s,cycle,target_L1_yaw,position_L1_yaw\n0,0,0,0\n0.02,1,0,0\n0.04,2,0,0\n")
    with pytest.raises(ConfigError, match="read_ms"):
        load_telemetry(path)


def test_a_log_of_another_character_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.csv"
    rows = ["t_s,read_ms,sent_ms,target_knee,position_knee"] + [
        f"{k * 0.02},0.5,1,0,0" for k in range(3)
    ]
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(ConfigError, match="knee"):
        Replay(load_character("spider"), load_telemetry(path), 1)


def test_sysid_writes_the_fit_and_reports_the_rmse(
    hidden_log: Path, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "fit"
    args = ["sysid", "--log", str(hidden_log), "--iterations", "16", "--out", str(out)]
    assert main([*args, "--refine", "1", "--json", "--quiet"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rmse_after_rad"] < report["rmse_before_rad"]
    assert report["cycles"] == 150 and set(report["fitted"]) == set(FIT_KEYS)
    assert set(report["uncertainty"]) == set(FIT_KEYS)
    assert report["uncertainty"]["latency_s"] >= 0.002  # at least one physics step
    fitted = load_servo_params(out / "servo_fit.toml")
    assert fitted.kp_scale == pytest.approx(report["fitted"]["kp_scale"])
    uncertainty = load_servo_uncertainty(out / "servo_fit.toml")
    assert uncertainty is not None
    assert uncertainty.kv_scale == pytest.approx(report["uncertainty"]["kv_scale"])
    xml = (out / "servo_fit.xml").read_text()
    assert '<default class="servo">' in xml and "frictionloss=" in xml and "delay=" in xml
    spec = mujoco.MjSpec.from_string(xml)  # a valid MJCF file
    assert spec is not None
    assert (out / "compare.png").stat().st_size > 10_000
    rows = (out / "sysid.csv").read_text().splitlines()
    assert rows[0] == "iteration,rmse_rad" and len(rows) > 16


def test_sysid_prints_each_value_with_its_uncertainty(
    hidden_log: Path, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "fit"
    args = ["sysid", "--log", str(hidden_log), "--iterations", "2", "--refine", "0"]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    line = capsys.readouterr().out
    for name in ("kp", "kv", "damping", "friction"):
        assert f"{name} x" in line
    assert line.count("±") == 5 and "latency" in line


def test_compare_plots_each_joint(hidden_log: Path, tmp_path: Path, capsys) -> None:
    params = tmp_path / "hidden.toml"
    params.write_text(HIDDEN.to_toml())
    png = tmp_path / "compare.png"
    args = ["compare", str(hidden_log), "--servo-params", str(params), "--out", str(png)]
    assert main([*args, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rmse_deg"]["hidden"] < 1e-6 < report["rmse_deg"]["nominal"]
    assert png.stat().st_size > 10_000


def test_sysid_errors_exit_2(tmp_path: Path, capsys) -> None:
    assert main(["sysid", "--log", str(tmp_path / "none.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["sysid", "--log", str(tmp_path / "none.csv"), "--refine", "-1"]) == 2
    assert "--refine -1" in capsys.readouterr().err
