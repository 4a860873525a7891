"""The deploy runtime imports neither MuJoCo nor sim2real.sim (a Raspberry Pi runs it)."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "mujoco" or name.startswith("mujoco.") or name.startswith("sim2real.sim"):
            raise ImportError(f"{name} is blocked in this test")
sys.meta_path.insert(0, Block())
import sim2real.deploy.loop, sim2real.deploy.safety, sim2real.deploy.telemetry
import sim2real.hal, sim2real.hal.dynamixel, sim2real.hal.mock, sim2real.servos
import sim2real.policy.onnx_policy, sim2real.emulator.process, sim2real.cli.deploy
from sim2real.cli import main
# the whole deploy command, on mock servos, with MuJoCo unimportable
code = main(["deploy", "--policy", sys.argv[1], "--mock", "--seconds", "0.2", "--json"])
assert code == 0, code
assert "mujoco" not in sys.modules and not any(m.startswith("sim2real.sim") for m in sys.modules)
print("isolated")
"""


def test_deploy_runs_without_mujoco(tmp_path) -> None:
    from pathlib import Path

    from sim2real.policy.onnx_export import export_policy

    onnx_path = tmp_path / "spider.onnx"
    export_policy(Path("models/spider/policy.json"), onnx_path)
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(onnx_path)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("isolated")
