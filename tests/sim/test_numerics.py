"""sim/numerics.py: what a simulated figure's floating point came from."""

import json

import mujoco
import numpy as np

from sim2real.sim.numerics import numerics, numpy_kernels


def test_numerics_names_the_libraries_of_this_process():
    info = numerics()
    assert info["numpy"] == np.__version__ and info["mujoco"] == mujoco.__version__
    assert info["python"].count(".") == 2 and info["machine"]
    json.dumps(info)  # it goes into policy files and evaluate --json


def test_numpy_kernels_are_the_baseline_and_the_dispatch_targets_this_cpu_runs():
    from numpy._core import _multiarray_umath as umath

    kernels = numpy_kernels()
    baseline = list(umath.__cpu_baseline__)
    assert kernels[: len(baseline)] == baseline
    for target in kernels[len(baseline) :]:
        assert target in umath.__cpu_dispatch__ and umath.__cpu_features__[target]
