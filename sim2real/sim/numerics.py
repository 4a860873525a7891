"""What a simulated figure's floating point came from: library versions and CPU features.

A ride on the snowboarder's bumps is chaotic: a change of 1e-12 in a weight redraws
which layouts it falls on (models/snowboarder/README.md). numpy picks its SIMD kernels
(``tanh``, ``einsum``) for the CPU it runs on, so the same command on a CPU with other
vector extensions, or with another numpy or MuJoCo, gives other rides of the same
distribution. Policy files record this next to the command that made them
(``provenance.numerics``) and ``evaluate --json`` prints it, so that a figure that does
not come back ride for ride can be told apart from a bug.
"""

from __future__ import annotations

import platform
from typing import Any

import mujoco
import numpy as np

#: numpy's x86 and Arm vector extensions worth naming (the widest decides the kernels)
_SIMD_NAMES = ("SSE42", "AVX", "FMA3", "AVX2", "AVX512F", "AVX512_SKX", "NEON", "ASIMD", "SVE")


def numpy_simd() -> list[str]:
    """The vector extensions of this CPU that numpy's kernels use (empty if unknown)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # numpy < 2 or a build without runtime dispatch
        return []
    return [name for name in _SIMD_NAMES if features.get(name)]


def numerics() -> dict[str, Any]:
    """The versions and CPU features that a simulated figure depends on."""
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "machine": platform.machine(),
        "numpy_simd": numpy_simd(),
    }
