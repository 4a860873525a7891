"""The CLI end to end: determinism of `anneal`, evaluate's JSON, and every bad-input error."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from sim2real.cli import main
from sim2real.config import load_task
from sim2real.errors import ConfigError
from sim2real.sim.scene import load_scene

SHORT = ["--iterations", "30", "--episode-seconds", "1", "--quiet"]


def _params(out: Path) -> dict:
    return json.loads((out / "policy.json").read_text())["params"]


def test_anneal_writes_policy_csv_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["anneal", "spider", "--seed", "7", "--out", str(out), *SHORT]) == 0
    assert {p.name for p in out.iterdir()} >= {"policy.json", "anneal.csv", "anneal.png"}
    header = (out / "anneal.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["iteration", "temperature", "fitness", "best_fitness", "accepted"]
    assert len((out / "anneal.csv").read_text().splitlines()) == 1 + 31
    policy = json.loads((out / "policy.json").read_text())
    assert policy["provenance"]["command"].startswith("sim2real anneal spider --seed 7")
    assert policy["provenance"]["iterations"] == 30


def test_same_seed_same_policy(tmp_path: Path) -> None:
    for name in ("a", "b"):
        assert main(["anneal", "spider", "--seed", "4", "--out", str(tmp_path / name), *SHORT]) == 0
    assert _params(tmp_path / "a") == _params(tmp_path / "b")
    assert main(["anneal", "spider", "--seed", "5", "--out", str(tmp_path / "c"), *SHORT]) == 0
    assert _params(tmp_path / "a") != _params(tmp_path / "c")


def test_evaluate_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    main(["anneal", "spider", "--out", str(out), *SHORT])
    capsys.readouterr()
    assert (
        main(["evaluate", str(out / "policy.json"), "--json", "--trials", "2", "--seconds", "1"])
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    for key in (
        "character",
        "trials",
        "seconds",
        "distance_mean_m",
        "distance_min_m",
        "distance_max_m",
        "falls",
    ):
        assert key in result
    assert result["character"] == "spider" and result["trials"] == 2 and result["seconds"] == 1.0
    assert result["distance_min_m"] <= result["distance_mean_m"] <= result["distance_max_m"]
    assert result["numerics"]["numpy"] == np.__version__  # what the rides were computed with


# --- bad input -------------------------------------------------------------------------


def _error(capsys) -> str:
    return capsys.readouterr().err


def test_unknown_character_lists_the_valid_ones(tmp_path: Path, capsys) -> None:
    assert main(["anneal", "spidr", "--out", str(tmp_path / "x")]) == 2
    err = _error(capsys)
    assert "unknown character 'spidr'" in err and "spider" in err


def test_unknown_terrain_lists_the_valid_ones(tmp_path: Path, capsys) -> None:
    assert main(["anneal", "spider", "--terrain", "lava", "--out", str(tmp_path / "x")]) == 2
    err = _error(capsys)
    assert "unknown terrain 'lava'" in err and "flat, rough, obstacles" in err


def test_evaluate_unknown_terrain(capsys) -> None:
    assert main(["evaluate", "models/spider/policy.json", "--terrain", "ice"]) == 2
    assert "valid terrains" in _error(capsys)


@pytest.mark.parametrize(
    "flags",
    [
        ["--iterations", "0"],
        ["--iterations", "-3"],
        ["--episode-seconds", "-1"],
        ["--episode-seconds", "0"],
        ["--seed", "-1"],
        ["--rate", "nan"],
    ],
)
def test_bad_numbers_are_refused(flags: list[str], tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["anneal", "spider", "--out", str(tmp_path / "x"), *flags])
    assert exc.value.code == 2
    assert "error" in _error(capsys)


def test_evaluate_negative_seconds_refused(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "models/spider/policy.json", "--seconds", "-2"])
    assert exc.value.code == 2


def test_rate_of_one_is_refused(tmp_path: Path, capsys) -> None:
    assert main(["anneal", "spider", "--rate", "1.5", "--out", str(tmp_path / "x"), *SHORT]) == 2
    assert "rate" in _error(capsys)


def test_existing_out_is_not_overwritten(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    assert main(["anneal", "spider", "--out", str(out), *SHORT]) == 2
    err = _error(capsys)
    assert "not empty" in err and "--force" in err
    assert (out / "keep.txt").read_text() == "precious"
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_unwritable_out_is_refused(tmp_path: Path, capsys) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    # root writes anywhere on a normal file system, but not into /proc
    target = Path("/proc/sim2real-run") if os.geteuid() == 0 else locked / "run"
    try:
        assert main(["anneal", "spider", "--out", str(target), *SHORT]) == 2
        assert "cannot create the directory" in _error(capsys)
    finally:
        locked.chmod(0o700)


def test_out_that_is_a_file_is_refused(tmp_path: Path, capsys) -> None:
    target = tmp_path / "file.txt"
    target.write_text("x")
    assert main(["anneal", "spider", "--out", str(target / "run"), *SHORT]) == 2
    assert main(["anneal", "spider", "--out", str(target), *SHORT]) == 2
    assert "not a directory" in _error(capsys)


def test_malformed_mjcf_names_the_file_and_line(spider_copy: Path, tmp_path: Path, capsys) -> None:
    xml = spider_copy / "spider.xml"
    lines = xml.read_text().splitlines()
    lines[40] = lines[40] + "<geom"  # an unclosed tag
    xml.write_text("\n".join(lines))
    assert main(["anneal", str(spider_copy), "--out", str(tmp_path / "x"), *SHORT]) == 2
    err = _error(capsys)
    assert "spider.xml" in err and "malformed MJCF" in err
    assert "line number=41" in err.lower()


def test_mjcf_that_does_not_compile_names_the_file(spider_copy: Path) -> None:
    xml = spider_copy / "spider.xml"
    xml.write_text(xml.read_text().replace('joint="L1_yaw"', 'joint="L1_yawn"'))
    with pytest.raises(ConfigError, match=r"scene\.xml \(with spider\.xml\).*L1_yawn"):
        load_scene(load_task(spider_copy))


def test_malformed_task_toml_names_the_file_and_line(spider_copy: Path, capsys) -> None:
    toml = spider_copy / "task.toml"
    toml.write_text(toml.read_text().replace("rate = 0.9998", "rate = = 0.9998"))
    assert main(["anneal", str(spider_copy), *SHORT]) == 2
    err = _error(capsys)
    assert "task.toml" in err and "line" in err


def test_unknown_task_key_is_named(spider_copy: Path) -> None:
    toml = spider_copy / "task.toml"
    toml.write_text(toml.read_text().replace("moves_per_iteration", "moves_per_iter"))
    with pytest.raises(ConfigError, match=r"\[anneal\] has unknown key\(s\): moves_per_iter"):
        load_task(spider_copy)


def test_bad_task_value_is_named(spider_copy: Path) -> None:
    toml = spider_copy / "task.toml"
    toml.write_text(toml.read_text().replace("sim_dt = 0.002", "sim_dt = 0.003"))
    with pytest.raises(ConfigError, match=r"task.toml: \[control\] sim_dt"):
        load_task(spider_copy)


def test_no_command_prints_help_and_exits_2(capsys) -> None:
    assert main([]) == 2
    assert "anneal" in capsys.readouterr().out


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_a_command_without_its_own_handlers_unwinds_on_sigterm_and_sighup(
    monkeypatch, capsys, signum
) -> None:
    """bench (like sysid and import-x3d) is unwound as by Ctrl-C: finally blocks run."""
    unwound = []

    def bench_that_is_stopped(*args, **kwargs):
        try:
            os.kill(os.getpid(), signum)
            time.sleep(5)  # the handler raises before this ends
        finally:
            unwound.append(True)

    monkeypatch.setattr("sim2real.bench.run_bench", bench_that_is_stopped)
    outer = signal.signal(signum, signal.SIG_DFL)  # as a shell starts it (not under nohup)
    try:
        assert main(["bench", "--models", "spider"]) == 128 + signum
        assert unwound == [True]
        assert f"stopped by {signal.Signals(signum).name}" in capsys.readouterr().err
        assert signal.getsignal(signum) is signal.SIG_DFL  # restored after the command
    finally:
        signal.signal(signum, outer)


def test_a_hangup_the_process_ignores_stays_ignored(monkeypatch) -> None:
    """Under ``nohup`` (SIGHUP ignored) a command goes on when its terminal hangs up."""
    finished = []

    def bench_that_hears_a_hangup(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGHUP)
        finished.append(True)
        return {"hung up": False}

    monkeypatch.setattr("sim2real.bench.run_bench", bench_that_hears_a_hangup)
    outer = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        assert main(["bench", "--models", "spider", "--json"]) == 0
        assert finished == [True]
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, outer)
