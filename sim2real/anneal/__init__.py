"""Simulated annealing with the paper's schedule (section 5): ask / tell / stop / result."""

from sim2real.anneal.annealer import Annealer, AnnealResult
from sim2real.anneal.schedule import Schedule

__all__ = ["AnnealResult", "Annealer", "Schedule"]
