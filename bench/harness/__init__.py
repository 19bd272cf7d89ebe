"""The harness: cells and their keys, jobs, sweeps, the logger, and the method lookup.

It runs the protocol (:mod:`bench.eval`) for every method on the same tasks and writes the
results store (:mod:`bench.results`).
"""
