"""Annealing runs: an optimizer of optim/ driven over simulated episodes.

engines.py (local threads or Ray), run.py (a run, end to end), checkpoint.py (resume).
"""
