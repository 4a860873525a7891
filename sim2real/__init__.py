"""sim2real: anneal PD-target locomotion controllers in MuJoCo and carry them onto servos."""

__version__ = "0.1.0"
