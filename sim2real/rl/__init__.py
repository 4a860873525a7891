"""Reinforcement learning of the riders' networks: ``sim2real ppo``.

settings.py (what a run needs), learner.py (the policy's network as PPO's actor, the
critic, their optimizers), rollouts.py (many layouts stepped at once, the episodes'
transitions), checkpoint.py (the run's files), run.py (the loop). The algorithm itself
is optim/ppo.py (numpy only).
"""
