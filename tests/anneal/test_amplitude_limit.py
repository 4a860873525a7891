"""anneal --amplitude-limit: an FDC's amplitudes may grow past half their joint's range
(the sines then clip at the range), the policy records the limit, and the policies written
before it existed load as they did."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sim2real.characters import character_dir
from sim2real.cli import main
from sim2real.controllers import FrequencyDomainController
from sim2real.controllers.fdc import DEFAULT_AMPLITUDE_LIMIT
from sim2real.errors import ConfigError, PolicyMismatchError
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import load_character, load_policy_character, policy_params

SHIPPED = character_dir("spider") / "policy.json"
JOINTS = ("a", "b")
RANGE = np.array([[-0.5, 0.5], [-0.6, 0.9]])


def _amplitude_upper(fdc: FrequencyDomainController) -> np.ndarray:
    return fdc.space.upper[np.array(fdc.space.groups) == "amplitude"]


def test_the_limit_sets_each_amplitude_s_bound_as_a_fraction_of_the_range() -> None:
    default = FrequencyDomainController(JOINTS, RANGE, harmonics=2, frequency_hz=1.5)
    wide = FrequencyDomainController(
        JOINTS, RANGE, harmonics=2, frequency_hz=1.5, amplitude_limit=1.0
    )
    assert np.allclose(_amplitude_upper(default), [0.5, 0.5, 0.75, 0.75])
    assert np.allclose(_amplitude_upper(wide), [1.0, 1.0, 1.5, 1.5])
    assert "amplitude_limit" not in default.hyperparameters()  # older files stay valid
    assert wide.hyperparameters()["amplitude_limit"] == 1.0
    with pytest.raises(ConfigError, match="amplitude_limit"):
        FrequencyDomainController(JOINTS, RANGE, 2, 1.5, amplitude_limit=2.5)


def test_a_wide_amplitude_clips_into_a_squarer_wave_inside_the_range() -> None:
    fdc = FrequencyDomainController(JOINTS, RANGE, 1, 1.0, amplitude_limit=1.0)
    params = np.array([0.0, 0.15, 0.9, 1.2, 0.0, 0.0])  # offsets, amplitudes, phases
    t = np.linspace(0.0, 1.0, 201)
    targets = fdc.trajectory(params[None], t)[0]
    assert np.all(targets >= RANGE[:, 0] - 1e-12) and np.all(targets <= RANGE[:, 1] + 1e-12)
    at_a_limit = np.isclose(targets[:, 0], 0.5) | np.isclose(targets[:, 0], -0.5)
    assert 0.3 < at_a_limit.mean() < 0.8  # held at the range for much of the cycle


def test_a_policy_beyond_a_controller_s_limit_is_refused_by_joint() -> None:
    wide = FrequencyDomainController(JOINTS, RANGE, 1, 1.0, amplitude_limit=1.0)
    data = wide.params_to_json(np.array([0.0, 0.15, 0.9, 0.2, 0.0, 0.0]))
    narrow = FrequencyDomainController(JOINTS, RANGE, 1, 1.0)
    with pytest.raises(PolicyMismatchError, match=r"joint 'a'.*amplitude_limit 0\.5"):
        narrow.params_from_json(data)
    assert np.allclose(wide.params_from_json(data), [0.0, 0.15, 0.9, 0.2, 0.0, 0.0])


@pytest.fixture(scope="module")
def widened(tmp_path_factory) -> Path:
    """A 6-iteration fine-tune of the shipped gait with the amplitudes' limit at 1.0."""
    out = tmp_path_factory.mktemp("widened") / "run"
    args = ["anneal", "spider", "--init", str(SHIPPED), "--amplitude-limit", "1.0"]
    args += ["--seed", "3", "--iterations", "6", "--episode-seconds", "1", "--t-initial", "0.5"]
    assert main([*args, "--moves", "16", "--threads", "1", "--quiet", "--out", str(out)]) == 0
    return out / "policy.json"


def test_the_policy_records_the_limit_and_runs_on_the_task_as_it_is(widened: Path) -> None:
    policy = load_policy(widened)
    assert policy.hyperparameters["amplitude_limit"] == 1.0
    assert policy.provenance["amplitude_limit"] == 1.0
    character = load_policy_character(policy)  # the task says 0.5; the policy's 1.0 rules
    assert character.controller.amplitude_limit == 1.0
    params = policy_params(character, policy, widened)
    assert np.all(params <= character.controller.space.upper)
    with pytest.raises(PolicyMismatchError, match="amplitude_limit"):
        policy_params(load_character("spider"), policy, widened)


def test_init_from_a_widened_policy_needs_room_for_its_amplitudes(
    widened: Path, tmp_path: Path, capsys
) -> None:
    data = json.loads(widened.read_text())
    data["params"]["amplitude"][0][1] = 0.9  # joint 0's range is 1 rad: beyond 0.5 of it
    wide = tmp_path / "wide.json"
    wide.write_text(json.dumps(data))
    args = ["anneal", "spider", "--init", str(wide), "--iterations", "1", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "never")]) == 2
    assert "--amplitude-limit" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_the_shipped_policies_are_unchanged_and_an_mlp_has_no_such_setting() -> None:
    for name in ("policy.json", "policy_rig.json", "policy_adaptive.json"):
        policy = load_policy(character_dir("spider") / name)
        assert "amplitude_limit" not in policy.hyperparameters
        character = load_policy_character(policy)
        assert character.controller.amplitude_limit == DEFAULT_AMPLITUDE_LIMIT
    with pytest.raises(ConfigError, match="no setting amplitude_limit"):
        load_character("cyclist", controller_overrides={"amplitude_limit": 1.0})
