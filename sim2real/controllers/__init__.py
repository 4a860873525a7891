"""PD-target controllers: parameters (and observations) in, target joint angles [rad] out.

Each controller type (``fdc``, ``mlp``) is one module that holds its config section, its
parameter space, its numpy controller and its ONNX graph; ``registry`` lists them.
"""

from sim2real.controllers.base import Controller
from sim2real.controllers.fdc import FrequencyDomainController

__all__ = ["Controller", "FrequencyDomainController"]
