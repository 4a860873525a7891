"""A plain `pip install` (a wheel, not an editable install) finds the models and the policy.

Builds the wheel, installs it with no dependencies into a fresh venv that borrows
this environment's third-party packages (mujoco, numpy, ...) through a .pth
line, and evaluates the shipped spider policy from a directory outside the
checkout.
"""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_wheel_installs_and_evaluates_the_shipped_policy(tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(REPO)],
        check=True,
    )
    (wheel,) = wheels.glob("sim2real-*.whl")

    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    child_site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    # borrow third-party packages; a plain path line does not run this env's .pth files,
    # so an editable sim2real here stays invisible to the child
    Path(child_site, "borrowed.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--no-deps",
            "-q",
            str(wheel),
        ],
        check=True,
    )
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    where = subprocess.run(
        [
            str(python),
            "-c",
            "import sim2real, sim2real.characters as c; "
            "print(sim2real.__file__); print(c.models_root())",
        ],
        check=True,
        capture_output=True,
        text=True,
        cwd=outside,
    ).stdout.split()
    assert where[0].startswith(str(env_dir)) and where[1].startswith(str(env_dir))
    policy = Path(where[1]) / "spider" / "policy.json"
    assert policy.is_file()
    result = subprocess.run(
        [
            str(env_dir / "bin" / "sim2real"),
            "evaluate",
            str(policy),
            "--json",
            "--trials",
            "1",
            "--seconds",
            "2",
        ],
        check=True,
        capture_output=True,
        text=True,
        cwd=outside,
    )
    summary = json.loads(result.stdout)
    assert summary["character"] == "spider" and summary["trials"] == 1
    assert summary["distance_mean_m"] > 0.1
    # the rig file travels too: the hardware tools find it with no checkout around
    check = subprocess.run(
        [str(env_dir / "bin" / "sim2real"), "hw", "check", "--mock", "--json"],
        check=True,
        capture_output=True,
        text=True,
        cwd=outside,
    )
    report = json.loads(check.stdout)
    assert report["ok"] and report["rig"].startswith(str(env_dir))
