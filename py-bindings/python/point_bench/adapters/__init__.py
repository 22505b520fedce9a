"""Adapters between `point_bench.Driver` and external simulators.

Each adapter turns a simulator's state into the Driver's observation dict
(right-handed frame, SI units) and the Driver's ``(acceleration, steering)``
command back into the simulator's action, and may carry an evaluator for a
benchmark that lives in that simulator:

- :mod:`point_bench.adapters.highway_env`: ``highway-env`` (gymnasium), with
  the LaMPilot-style command set in ``data/highway_env/``.
"""
