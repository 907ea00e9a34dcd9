"""The one error type of the experiment tools (recording, replay, report)."""
from __future__ import annotations


class ExperimentError(Exception):
    """A bag, a message type or an experiment input that the tools cannot use."""
