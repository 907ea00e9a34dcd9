"""Emulated computers on one machine, for tests and benchmarks of the split graph.

Not used by the graph itself: network namespaces that stand for the camera computer, the chair
computer and an intruder's laptop on one switch, and the probe and intruder programs run in them.
"""
