"""The device side stays apart from the host side: the emulator never imports sim2real.hal."""

from __future__ import annotations

import subprocess
import sys


def test_emulator_does_not_import_the_hal() -> None:
    code = (
        "import sys, sim2real.emulator.server, sim2real.emulator.chain, "
        "sim2real.emulator.protocol, sim2real.emulator.process\n"
        "print(sorted(m for m in sys.modules if m.startswith('sim2real.hal')))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
