"""The optimizers: simulated annealing with the paper's schedule (section 5), one chain or
several in lockstep, and CMA-ES (pycma, an optional extra) as a baseline, over a declared
parameter space. numpy only (and pycma, imported when a CMAES is built), no MuJoCo.

Every optimizer offers ask / tell / stop / result (pycma's interface) and state / restore;
anneal/ drives one over simulated episodes, sysid/ over replays of a deploy log.
"""

from sim2real.optim.adaptive import AdaptiveAnnealer, StepAdaptation
from sim2real.optim.annealer import Annealer, AnnealResult, LogRow
from sim2real.optim.chains import SCHEMES, ChainSet
from sim2real.optim.cmaes import CMAES
from sim2real.optim.schedule import Schedule
from sim2real.optim.space import ParameterSpace

__all__ = [
    "CMAES",
    "SCHEMES",
    "AdaptiveAnnealer",
    "AnnealResult",
    "Annealer",
    "ChainSet",
    "LogRow",
    "ParameterSpace",
    "Schedule",
    "StepAdaptation",
]
