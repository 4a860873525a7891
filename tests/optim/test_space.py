"""The parameter space projects into its bounds; optim/ stands alone on numpy."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from sim2real.optim import ParameterSpace


def test_project_clips_bounded_and_wraps_periodic_parameters() -> None:
    space = ParameterSpace(
        names=("offset", "phase"),
        groups=("offset", "phase"),
        lower=np.array([-1.0, 0.0]),
        upper=np.array([1.0, 2.0 * np.pi]),
        periodic=np.array([False, True]),
    )
    projected = space.project(np.array([[3.0, 2.5 * np.pi], [-3.0, -0.5 * np.pi]]))
    assert np.allclose(projected, [[1.0, 0.5 * np.pi], [-1.0, 1.5 * np.pi]])
    assert space.size == 2


def test_optim_imports_no_mujoco_and_nothing_above_it() -> None:
    code = (
        "import sys, sim2real.optim\n"
        "mods = sorted(m for m in sys.modules if m.startswith('sim2real'))\n"
        "print(' '.join(mods), 'mujoco' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out[-1] == "False"  # no MuJoCo
    outside = [m for m in out[:-1] if m not in ("sim2real", "sim2real.errors")]
    assert all(m.startswith("sim2real.optim") for m in outside), outside
