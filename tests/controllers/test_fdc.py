"""The frequency-domain controller computes the paper's sum of sines, batched and clipped."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.controllers import FrequencyDomainController
from sim2real.errors import PolicyMismatchError

JOINTS = ("a", "b", "c")
RANGE = np.array([[-0.5, 0.5], [-0.6, 0.9], [-1.0, 1.0]])


def make(anneal_frequency: bool = False) -> FrequencyDomainController:
    return FrequencyDomainController(
        JOINTS, RANGE, harmonics=2, frequency_hz=1.5, anneal_frequency=anneal_frequency
    )


def test_parameter_layout_and_bounds() -> None:
    fdc = make()
    groups = fdc.space.groups
    assert groups.count("offset") == 3 and groups.count("amplitude") == 6
    assert groups.count("phase") == 6 and fdc.space.size == 15
    assert make(anneal_frequency=True).space.size == 16
    phase = np.array(groups) == "phase"
    assert np.all(fdc.space.periodic[phase]) and not np.any(fdc.space.periodic[~phase])


def test_targets_match_the_formula() -> None:
    fdc = make()
    rng = np.random.default_rng(0)
    params = fdc.space.project(rng.uniform(fdc.space.lower, fdc.space.upper) * 0.3)
    offset, amplitude, phase, _ = fdc.unpack(params)
    for t in (0.0, 0.13, 0.77, 2.5):
        expected = offset[0] + sum(
            amplitude[0, :, k - 1] * np.sin(2 * np.pi * k * 1.5 * t + phase[0, :, k - 1])
            for k in (1, 2)
        )
        expected = np.clip(expected, RANGE[:, 0], RANGE[:, 1])
        assert np.allclose(fdc.targets(params[None], np.zeros((1, 0)), np.array([t]))[0], expected)


def test_batched_equals_one_by_one_and_trajectory() -> None:
    fdc = make(anneal_frequency=True)
    rng = np.random.default_rng(1)
    params = np.stack([fdc.initial_params(rng) for _ in range(5)])
    times = np.arange(50) * 0.02
    traj = fdc.trajectory(params, times)
    for b in range(5):
        for i, t in enumerate(times):
            one = fdc.targets(params[b : b + 1], np.zeros((1, 0)), np.array([t]))[0]
            assert np.allclose(traj[b, i], one, atol=1e-12)


def test_outputs_are_clipped_to_joint_ranges() -> None:
    fdc = make()
    params = np.zeros(fdc.space.size)
    params[:3] = [0.5, 0.9, 1.0]  # offsets at the upper limits
    params[3:9] = 0.5  # plus large amplitudes
    out = fdc.trajectory(params[None], np.linspace(0, 2, 200))[0]
    assert np.all(out <= RANGE[:, 1] + 1e-12) and np.all(out >= RANGE[:, 0] - 1e-12)
    assert np.any(np.isclose(out, RANGE[:, 1]))


def test_phases_wrap_and_amplitudes_clip() -> None:
    fdc = make()
    params = np.zeros(fdc.space.size)
    params[9] = 7.0  # a phase past 2 pi
    params[3] = -1.0  # a negative amplitude
    projected = fdc.space.project(params)
    assert projected[9] == pytest.approx(7.0 - 2 * np.pi)
    assert projected[3] == 0.0


def test_json_round_trip_is_exact() -> None:
    fdc = make(anneal_frequency=True)
    params = fdc.initial_params(np.random.default_rng(4))
    assert np.array_equal(fdc.params_from_json(fdc.params_to_json(params)), params)


def test_json_with_wrong_shapes_is_refused() -> None:
    fdc = make()
    data = fdc.params_to_json(np.zeros(fdc.space.size))
    data["amplitude"] = data["amplitude"][:2]
    with pytest.raises(PolicyMismatchError, match="shapes"):
        fdc.params_from_json(data)
