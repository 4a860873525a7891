"""sim2real adapt: a deploy log in, a policy for that rig out; a stopped run continues."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim2real.anneal.adapt import AdaptSettings, adapt
from sim2real.anneal.interrupt import StopRequest
from sim2real.characters import character_dir
from sim2real.cli import main
from sim2real.policy.onnx_policy import OnnxPolicy
from sim2real.policy.policy_file import load_policy
from sim2real.rig import default_rig_path
from tests.sim.conftest import HIDDEN, write_log

SHIPPED = character_dir("spider") / "policy.json"


@pytest.fixture(scope="module")
def rig_log(tmp_path_factory) -> Path:
    """3 s of the shipped gait on servos the model does not know, as a deploy --log CSV."""
    path = tmp_path_factory.mktemp("adapt") / "first_walk.csv"
    write_log(path, HIDDEN)
    return path


def small_run(log: Path, out: Path, iterations: int, policy: Path = SHIPPED) -> AdaptSettings:
    """An adapt run short enough for a test: a fit of 8 iterations, one evaluation trial."""
    return AdaptSettings(
        log=log,
        policy=policy,
        rig=default_rig_path(),
        out=out,
        iterations=iterations,
        sysid_iterations=8,
        eval_trials=1,
        threads=1,
    )


def shipped_with(folder: Path, name: str, **fields: object) -> Path:
    """A copy of the shipped policy with ``fields`` replaced, written to ``folder/name``."""
    path = folder / name
    path.write_text(json.dumps({**json.loads(SHIPPED.read_text()), **fields}))
    return path


def test_adapt_writes_a_policy_for_the_fitted_servos(rig_log: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "adapted"
    args = ["adapt", "--log", str(rig_log), "--policy", str(SHIPPED), "--out", str(out)]
    small = ["--iterations", "3", "--sysid-iterations", "8", "--trials", "1", "--quiet"]
    assert main([*args, *small, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for name in ("policy.json", "policy.onnx", "servo_fit.toml", "adapt.json", "adapt.png"):
        assert (out / name).is_file(), name
    assert json.loads((out / "adapt.json").read_text()) == report
    assert set(report["distance_m"]) == {"original", "adapted"}
    assert set(report["distance_m"]["adapted"]) == {"nominal", "fitted"}
    assert report["fine_tune"]["iterations"] == 3
    assert report["fine_tune"]["amplitude_limit"] == 1.0  # room for a squarer wave
    adapted = load_policy(out / "policy.json")
    assert adapted.hyperparameters["amplitude_limit"] == 1.0
    provenance = adapted.provenance
    assert provenance["servo_params"]["file"] == str(out / "servo_fit.toml")
    assert provenance["init_policy"]["file"] == str(SHIPPED)
    assert provenance["command"].startswith("sim2real adapt --log")
    fitted = report["servo_fit"]["fitted"]
    assert OnnxPolicy(out / "policy.onnx").servo_params == pytest.approx(fitted)


def test_a_stopped_adapt_continues_where_it_stopped(rig_log: Path, tmp_path: Path) -> None:
    settings = small_run(rig_log, tmp_path / "adapted", 4)
    stop = StopRequest()

    def ctrl_c_in_the_fine_tune(stage: str) -> None:
        if stage == "fine-tune":
            stop.request()  # as if Ctrl-C came during its first iteration

    first = adapt(settings, progress=False, stop=stop, on_stage=ctrl_c_in_the_fine_tune)
    assert first.stopped_by == "SIGINT"
    assert (settings.out / "anneal" / "checkpoint.json").is_file()
    assert not (settings.out / "adapt.json").exists()
    fit_written = (settings.out / "sysid" / "sysid.json").stat().st_mtime_ns
    second = adapt(settings, progress=False)
    assert second.stopped_by is None
    assert second.report["fine_tune"]["iterations"] == 4
    assert (settings.out / "sysid" / "sysid.json").stat().st_mtime_ns == fit_written  # reused


def test_adapt_refuses_bad_inputs_before_writing(tmp_path: Path, capsys) -> None:
    out = tmp_path / "never"
    missing = tmp_path / "missing.csv"
    args = ["adapt", "--log", str(missing), "--policy", str(SHIPPED), "--out", str(out)]
    assert main(args) == 2
    assert "missing.csv" in capsys.readouterr().err
    assert not out.exists()


def test_a_stop_during_the_fit_abandons_it(rig_log: Path, tmp_path: Path) -> None:
    class StopAtOnce(StopRequest):
        @property
        def requested(self) -> bool:  # Ctrl-C came while the fit ran
            return True

        @property
        def signal_name(self) -> str:
            return "SIGTERM"

    settings = AdaptSettings(
        log=rig_log, policy=SHIPPED, rig=default_rig_path(), out=tmp_path / "a", sysid_iterations=8
    )
    result = adapt(settings, progress=False, stop=StopAtOnce())
    assert result.stopped_by == "SIGTERM"
    assert not (settings.out / "sysid" / "sysid.json").exists()
    assert not (settings.out / "anneal").exists()


def test_other_settings_in_the_same_out_are_refused_until_force(
    rig_log: Path, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "adapted"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    base = ["adapt", "--log", str(rig_log), "--policy", str(SHIPPED), "--out", str(out)]
    small = ["--sysid-iterations", "8", "--trials", "1", "--quiet"]
    assert main([*base, *small, "--iterations", "2"]) == 0
    capsys.readouterr()
    assert main([*base, *small, "--iterations", "3"]) == 2
    assert "iterations" in capsys.readouterr().err
    assert main([*base, *small, "--iterations", "3", "--force"]) == 0
    assert json.loads((out / "adapt.json").read_text())["fine_tune"]["iterations"] == 3
    assert (out / "notes.txt").read_text() == "mine"  # --force removes only adapt's files


def test_a_stop_after_the_fine_tune_skips_export_and_evaluation(rig_log: Path, tmp_path: Path):
    """Ctrl-C after the fine-tune's last iteration: stopped (exit 130), no report; the rerun
    does what was left."""
    settings = small_run(rig_log, tmp_path / "adapted", 2)
    for at in ("export", "evaluate"):
        stop = StopRequest()

        def ctrl_c(stage: str, at: str = at, stop: StopRequest = stop) -> None:
            if stage == at:
                stop.request()

        result = adapt(settings, progress=False, stop=stop, on_stage=ctrl_c)
        assert result.stopped_by == "SIGINT", at
        assert not (settings.out / "adapt.json").exists(), at
        if at == "export":
            assert not (settings.out / "policy.onnx").exists()
    assert adapt(settings, progress=False).stopped_by is None
    assert (settings.out / "adapt.json").is_file()


def test_a_bad_t_initial_is_refused_before_the_fit(rig_log: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "never"
    args = ["adapt", "--log", str(rig_log), "--policy", str(SHIPPED), "--out", str(out)]
    assert main([*args, "--t-initial", "0.001", "--quiet"]) == 2  # spider's t_final: 0.001
    assert "--t-initial" in capsys.readouterr().err
    assert not out.exists()


def test_a_policy_of_another_model_is_refused_before_the_fit(
    rig_log: Path, tmp_path: Path, capsys
) -> None:
    other = shipped_with(tmp_path, "other_model.json", model_sha256="0" * 64)
    out = tmp_path / "never"
    args = ["adapt", "--log", str(rig_log), "--policy", str(other), "--out", str(out)]
    assert main([*args, "--quiet"]) == 2
    assert "other_model.json" in capsys.readouterr().err
    assert not out.exists()


def test_a_policy_at_a_rate_the_task_cannot_run_is_refused_by_name(
    rig_log: Path, tmp_path: Path, capsys
) -> None:
    # the task's latency_steps (up to 3) outlast the history kept at 0.04 s
    slow = shipped_with(tmp_path, "policy_25hz.json", control_dt=0.04)
    out = tmp_path / "never"
    args = ["adapt", "--log", str(rig_log), "--policy", str(slow), "--out", str(out)]
    assert main([*args, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"--policy {slow}: control_dt 0.04 s" in err and "latency_steps" in err
    assert not out.exists()


def test_force_with_a_bad_input_keeps_the_run_it_would_clear(
    rig_log: Path, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "adapted"
    out.mkdir()
    (out / "policy.json").write_text("{}")  # a finished run's file
    args = ["adapt", "--log", str(rig_log), "--policy", str(SHIPPED)]
    assert main([*args, "--out", str(out), "--force", "--t-initial", "0.001", "--quiet"]) == 2
    assert "--t-initial" in capsys.readouterr().err
    assert (out / "policy.json").read_text() == "{}"


def test_a_log_of_another_character_leaves_no_out(tmp_path: Path, capsys) -> None:
    log = tmp_path / "knee.csv"
    rows = ["t_s,read_ms,sent_ms,target_knee,position_knee"]
    log.write_text("\n".join(rows + [f"{k * 0.02},0.5,1,0,0" for k in range(3)]) + "\n")
    out = tmp_path / "never"
    args = ["adapt", "--log", str(log), "--policy", str(SHIPPED), "--out", str(out), "--quiet"]
    assert main(args) == 2
    assert "knee" in capsys.readouterr().err
    assert not out.exists()  # nothing (no adapt_settings.json) blocks the corrected rerun


def test_a_policy_of_another_character_than_the_rig_s_is_refused(
    rig_log: Path, tmp_path: Path, capsys
) -> None:
    other = character_dir("cyclist") / "policy.json"
    out = tmp_path / "never"
    args = ["adapt", "--log", str(rig_log), "--policy", str(other), "--out", str(out)]
    assert main([*args, "--quiet"]) == 2
    assert "'cyclist'" in capsys.readouterr().err
    assert not out.exists()


def test_a_policy_at_another_rate_is_fine_tuned_at_its_own(rig_log: Path, tmp_path: Path) -> None:
    # a policy trained with anneal --control-dt runs at its own period; adapt must not
    # hand back one at the task's (0.02 s) that deploy would then run at another rate
    fast = shipped_with(tmp_path, "policy_100hz.json", control_dt=0.01)
    settings = small_run(rig_log, tmp_path / "adapted", 2, policy=fast)
    result = adapt(settings, progress=False)
    assert result.stopped_by is None
    assert load_policy(settings.out / "policy.json").control_dt == 0.01
    assert OnnxPolicy(settings.out / "policy.onnx").control_dt == pytest.approx(0.01)
