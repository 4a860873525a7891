"""`sim2real import-x3d` end to end: writes a folder that anneals; exit 2 on bad input."""

from __future__ import annotations

from pathlib import Path

from conftest import body, leg, two_legs

from sim2real.cli import main
from sim2real.config import load_task
from sim2real.controllers.registry import controller_config
from sim2real.sim.character import load_character


def test_import_writes_a_character_that_loads_and_anneals(
    write_x3d, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "biped"
    assert main(["import-x3d", str(write_x3d(two_legs())), "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["biped.xml", "scene.xml", "task.toml"]
    assert "2 actuated" in capsys.readouterr().out
    task = load_task(out)  # the skeleton passes the strict task.toml schema
    controller = controller_config(task.controller)
    assert (task.name, task.root_body, task.fitness.type, controller.type) == (
        "biped",
        "body",
        "walk",
        "fdc",
    )
    character = load_character(out)
    assert character.scene.joint_names == ("left_hip", "right_hip")
    run = tmp_path / "run"
    args = ["anneal", str(out), "--iterations", "5", "--episode-seconds", "0.5", "--quiet"]
    assert main([*args, "--out", str(run)]) == 0
    assert (run / "policy.json").is_file()


def test_existing_files_are_kept_without_force(write_x3d, tmp_path: Path, capsys) -> None:
    out = tmp_path / "biped"
    path = write_x3d(two_legs())
    assert main(["import-x3d", str(path), "-o", str(out)]) == 0
    (out / "task.toml").write_text((out / "task.toml").read_text().replace("10.0", "3.0"))
    before = {p.name: p.read_text() for p in out.iterdir()}
    capsys.readouterr()
    assert main(["import-x3d", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "already has biped.xml, scene.xml, task.toml" in err and "--force" in err
    assert {p.name: p.read_text() for p in out.iterdir()} == before
    # --model-only replaces the model and keeps the tuned task.toml
    assert main(["import-x3d", str(path), "-o", str(out), "--model-only", "--force"]) == 0
    assert (out / "task.toml").read_text() == before["task.toml"]
    assert main(["import-x3d", str(path), "-o", str(out), "--force"]) == 0
    assert "seconds = 10.0" in (out / "task.toml").read_text()


def test_bad_marker_exits_2_naming_file_and_marker(write_x3d, tmp_path: Path, capsys) -> None:
    bad = write_x3d(body(leg("left", 0.05, {"type": "hinge"}) + leg("right", -0.05)))
    out = tmp_path / "biped"
    assert main(["import-x3d", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sim2real import-x3d: error: ")
    assert bad.name in err and "'joint_left_hip'" in err and "range: missing field" in err
    assert not out.exists() or not any(out.iterdir())  # nothing written


def test_missing_file_and_bad_name_exit_2(tmp_path: Path, write_x3d, capsys) -> None:
    assert main(["import-x3d", str(tmp_path / "none.x3d"), "-o", str(tmp_path / "x")]) == 2
    assert "none.x3d: file not found" in capsys.readouterr().err
    assert main(["import-x3d", str(write_x3d(two_legs())), "-o", str(tmp_path / "my-robot")]) == 2
    assert "pass --name" in capsys.readouterr().err
    out = tmp_path / "my-robot"
    assert main(["import-x3d", str(write_x3d(two_legs())), "-o", str(out), "--name", "bot"]) == 0
    assert (out / "bot.xml").is_file()


def test_density_flag(write_x3d, tmp_path: Path) -> None:
    for density in ("1000", "2000"):
        out = tmp_path / f"d{density}"
        assert (
            main(["import-x3d", str(write_x3d(two_legs())), "-o", str(out), "--density", density])
            == 0
        )
    light = load_character(tmp_path / "d1000").scene.model.body("body").mass[0]
    heavy = load_character(tmp_path / "d2000").scene.model.body("body").mass[0]
    assert abs(heavy - 2 * light) < 1e-9 and abs(light - 1000 * 0.2 * 0.04 * 0.1) < 1e-9
