"""The deploy-side packages import without MuJoCo (a Raspberry Pi runs them)."""

from __future__ import annotations

import subprocess
import sys

BLOCK_MUJOCO = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "mujoco" or name.startswith("mujoco.") or name.startswith("sim2real.sim"):
            raise ImportError(f"{name} is blocked in this test")
sys.meta_path.insert(0, Block())
import sim2real.servos, sim2real.hal, sim2real.hal.mock, sim2real.hal.dynamixel
import sim2real.emulator.protocol, sim2real.cli.hw
assert "mujoco" not in sys.modules, "mujoco was imported"
print("ok")
"""


def test_hal_and_servos_import_without_mujoco() -> None:
    result = subprocess.run([sys.executable, "-c", BLOCK_MUJOCO], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
