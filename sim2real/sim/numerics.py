"""What a simulated figure's floating point came from: library versions and CPU kernels.

A ride on the snowboarder's bumps is chaotic: a change of 1e-12 in a weight redraws
which layouts it falls on (models/snowboarder/README.md). numpy picks its SIMD kernels
(``tanh``, ``arcsin``, ``einsum``) for the CPU it runs on, so the same command on a CPU
with other vector extensions, or with another numpy or MuJoCo, gives other rides of the
same distribution. Policy files record this next to the command that made them
(``provenance.numerics``) and ``evaluate --json`` prints it, so that a figure that does
not come back ride for ride can be told apart from a bug.
"""

from __future__ import annotations

import platform
from typing import Any

import mujoco
import numpy as np


def numpy_kernels() -> list[str]:
    """The CPU targets numpy's kernels are built for and run here: its build baseline
    (e.g. ``X86_V2``) and the dispatch targets this CPU enables (e.g. ``X86_V3``, the
    AVX2 and FMA3 kernels; ``X86_V4``, AVX-512). ``NPY_DISABLE_CPU_FEATURES`` turns
    dispatch targets off, and changes chaotic rides with them. Empty if numpy does not
    say (numpy < 2)."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:
        return []
    baseline = list(getattr(umath, "__cpu_baseline__", []))
    features = getattr(umath, "__cpu_features__", {})
    dispatch = [t for t in getattr(umath, "__cpu_dispatch__", []) if features.get(t)]
    return baseline + dispatch


def numerics() -> dict[str, Any]:
    """The versions and CPU features that a simulated figure depends on."""
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "machine": platform.machine(),
        "numpy_kernels": numpy_kernels(),
    }
