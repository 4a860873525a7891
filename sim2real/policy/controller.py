"""Rebuild a policy file's controller from the file alone (no MuJoCo needed)."""

from __future__ import annotations

import numpy as np

from sim2real.controllers.base import Controller
from sim2real.controllers.registry import rebuild_controller
from sim2real.policy.policy_file import PolicyFile


def controller_from_policy(policy: PolicyFile) -> tuple[Controller, np.ndarray]:
    """The controller a policy file describes, and its parameter vector."""
    controller = rebuild_controller(
        policy.controller_type, policy.joint_names, policy.hyperparameters
    )
    return controller, controller.params_from_json(policy.params)
