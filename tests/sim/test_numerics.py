"""sim/numerics.py: what a simulated figure's floating point came from."""

import json

import mujoco
import numpy as np

from sim2real.sim.numerics import numerics, numpy_simd


def test_numerics_names_the_libraries_of_this_process():
    info = numerics()
    assert info["numpy"] == np.__version__ and info["mujoco"] == mujoco.__version__
    assert info["python"].count(".") == 2 and info["machine"]
    json.dumps(info)  # it goes into policy files and evaluate --json


def test_numpy_simd_lists_only_extensions_numpy_reports_enabled():
    from numpy._core._multiarray_umath import __cpu_features__ as features

    names = numpy_simd()
    assert all(features[name] for name in names)
    assert len(set(names)) == len(names)
