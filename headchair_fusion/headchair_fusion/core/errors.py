"""Domain errors of the headchair_fusion core."""
from __future__ import annotations


class FusionError(Exception):
    """Base error of the fusion core (bad parameters, bad samples)."""


class ConfigError(FusionError, ValueError):
    """A fusion parameter is out of range or inconsistent."""
