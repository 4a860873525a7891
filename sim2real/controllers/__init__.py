"""PD-target controllers: parameters (and observations) in, target joint angles [rad] out."""

from sim2real.controllers.base import Controller, ParameterSpace
from sim2real.controllers.fdc import FrequencyDomainController

__all__ = ["Controller", "FrequencyDomainController", "ParameterSpace"]
