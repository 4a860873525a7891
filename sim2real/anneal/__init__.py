"""Annealing runs: an optimizer of optim/ driven over simulated episodes.

settings.py (a run's settings, its folder, schedule and optimizer), engines.py (local
threads or Ray), run.py (the loop), log.py (anneal.csv), checkpoint.py (resume),
observers.py (what UIs see of a run; they live in viz/ and are handed to the run).
"""
