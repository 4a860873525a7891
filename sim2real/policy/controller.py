"""Rebuild a policy file's controller from the file alone (no MuJoCo needed)."""

from __future__ import annotations

import numpy as np

from sim2real.controllers.base import Controller
from sim2real.controllers.fdc import FrequencyDomainController
from sim2real.controllers.mlp import MLPController
from sim2real.errors import PolicyMismatchError
from sim2real.policy.policy_file import PolicyFile


def controller_from_policy(policy: PolicyFile) -> tuple[Controller, np.ndarray]:
    """The controller a policy file describes, and its parameter vector."""
    hyper = policy.hyperparameters
    if policy.controller_type == "fdc":
        try:
            controller = FrequencyDomainController(
                policy.joint_names,
                np.asarray(hyper["joint_range"], dtype=np.float64),
                harmonics=int(hyper["harmonics"]),
                frequency_hz=float(hyper["frequency_hz"]),
                anneal_frequency=bool(hyper["anneal_frequency"]),
                frequency_range_hz=tuple(hyper["frequency_range_hz"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise PolicyMismatchError(f"FDC hyper-parameters are incomplete: {exc}") from exc
        return controller, controller.params_from_json(policy.params)
    if policy.controller_type == "mlp":
        try:
            controller = MLPController(
                policy.joint_names,
                np.asarray(hyper["joint_range"], dtype=np.float64),
                tuple(hyper["observation_names"]),
                hidden=tuple(hyper["hidden"]),
                weight_limit=float(hyper["weight_limit"]),
                observation_scale=tuple(hyper["observation_scale"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise PolicyMismatchError(f"MLP hyper-parameters are incomplete: {exc}") from exc
        return controller, controller.params_from_json(policy.params)
    raise PolicyMismatchError(
        f"cannot rebuild a {policy.controller_type!r} controller; known types: fdc, mlp"
    )
