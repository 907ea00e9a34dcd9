"""Declaring node parameters with descriptors (units, ranges, read_only) in one line each."""
from __future__ import annotations

from typing import List, Optional, Sequence, Union

from headchair_common.params import descriptor
from rclpy.node import Node

Value = Union[bool, float, str, List[float]]


def declare(node: Node, name: str, default: Value, description: str,
            lo: Optional[float] = None, hi: Optional[float] = None, read_only: bool = True,
            choices: Sequence[str] = ()) -> Value:
    """Declare ``name`` with a descriptor and return its value (from YAML/overrides or default).

    Safety-relevant values are read_only: they are set once at launch from the per-user YAML,
    never changed under a moving chair.
    """
    desc = descriptor(description, lo, hi, read_only=read_only, choices=choices)
    value = node.declare_parameter(name, default, desc).value
    if choices and value not in choices:
        raise ValueError(f'parameter {name}={value!r} must be one of {list(choices)}')
    return value
