"""bench: transferring human hand motion to dexterous robot hands.

Importing the package sets ``OMP_WAIT_POLICY=PASSIVE`` unless the environment already sets
it: idle OpenMP threads then sleep instead of spinning. Without it, torch's second
gradient-step thread busy-waits after every policy forward pass of a PPO rollout and takes
CPU from the environment workers on a 2-core machine (``benchmarks/train_speed.py``
measures both). libgomp reads the variable once, when torch loads, so this takes effect only
where ``bench`` is imported before ``torch``; the numbers are the same either way.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
