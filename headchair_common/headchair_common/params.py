"""Parameter descriptors: a description, an inclusive range and read_only in one call.

rclpy enforces the range itself (values outside are refused with the endpoints in the reason),
so a node only states the range once, next to the description a user reads.
"""
from __future__ import annotations

from typing import List, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

__all__ = ['UndeclaredParameterError', 'check_declared', 'descriptor', 'undeclared_overrides']


class UndeclaredParameterError(ValueError):
    """A parameter file or ``-p`` sets a key the node does not declare."""


def descriptor(text: str, lo: Optional[float] = None, hi: Optional[float] = None,
               integer: bool = False, read_only: bool = True,
               choices: Sequence[str] = ()) -> ParameterDescriptor:
    """Build a ParameterDescriptor with an inclusive range and, optionally, a closed set of words.

    Read-only is the default: safety-relevant values are set once at launch from the per-user
    YAML, never changed under a moving chair. ``choices`` is only documented in
    ``additional_constraints``; the node checks the value (rclpy has no string-set constraint).
    """
    d = ParameterDescriptor(description=text, read_only=read_only)
    if lo is not None and hi is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    if choices:
        d.additional_constraints = 'one of: ' + ', '.join(choices)
    return d


def undeclared_overrides(node: Node) -> List[str]:
    """Keys given to ``node`` (parameter files addressed to it, ``-p``) that it never declared.

    rclpy keeps such overrides without a word, so a misspelled gain would silently leave the
    default in force. Call after the node declared all its parameters. rclpy 7 offers the
    overrides only as ``Node._parameter_overrides`` (no public accessor).
    """
    overrides = getattr(node, '_parameter_overrides', {}) or {}
    return sorted(k for k in overrides if not node.has_parameter(k))


def check_declared(node: Node) -> None:
    """Raise UndeclaredParameterError naming every undeclared key and the node it was given to."""
    unknown = undeclared_overrides(node)
    if unknown:
        declared = ', '.join(sorted(node.get_parameters_by_prefix('')))
        raise UndeclaredParameterError(
            f'{node.get_fully_qualified_name()} declares no parameter '
            f'{", ".join(repr(k) for k in unknown)} (set by a parameter file or -p: misspelled, '
            f'or meant for another node?); it declares: {declared}')
