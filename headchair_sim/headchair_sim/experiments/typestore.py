"""Message definitions for bags: rosbags' Jazzy store plus any installed package's .msg files.

Why not only the Jazzy store: headchair_msgs (and whatever a user adds) are not in it, and a bag
is only self-describing (Foxglove, rosbags on another machine) if every definition is embedded.
The .msg text is read from ``<prefix>/share/<pkg>/msg/`` of the install prefixes, the same place
``ros2 interface show`` reads, so no definition is duplicated in this code.
"""
from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path
from typing import Iterable, List, Optional

from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.store import Typestore

from .errors import ExperimentError

__all__ = ['build_typestore', 'ensure_type', 'header_first', 'install_prefixes',
           'message_class']


def install_prefixes() -> List[Path]:
    """Install prefixes to search for interface definitions, most specific first."""
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    return list(dict.fromkeys(prefixes))


def _msg_dir(package: str, prefixes: Iterable[Path]) -> Optional[Path]:
    for prefix in prefixes:
        candidate = prefix / 'share' / package / 'msg'
        if candidate.is_dir():
            return candidate
    return None


def _register_package(store: Typestore, package: str, prefixes: Iterable[Path]) -> bool:
    """Register every .msg of ``package`` (so relative names like EyeState resolve)."""
    folder = _msg_dir(package, prefixes)
    if folder is None:
        return False
    types = {}
    for path in sorted(folder.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
    store.register(types)
    return True


def ensure_type(store: Typestore, msgtype: str,
                prefixes: Optional[Iterable[Path]] = None) -> None:
    """Make ``msgtype`` ('pkg/msg/Name') known to ``store`` or raise ExperimentError."""
    if msgtype in store.fielddefs:
        return
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise ExperimentError(f'not a message type name: {msgtype!r} (expected pkg/msg/Name)')
    search = list(prefixes) if prefixes is not None else install_prefixes()
    if not _register_package(store, parts[0], search) or msgtype not in store.fielddefs:
        where = ', '.join(str(p / 'share' / parts[0] / 'msg') for p in search)
        raise ExperimentError(f'no definition for {msgtype} (looked in {where})')


def build_typestore(packages: Iterable[str] = ('headchair_msgs',)) -> Typestore:
    """A fresh Jazzy typestore with ``packages``' messages registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    prefixes = install_prefixes()
    for package in packages:
        if not _register_package(store, package, prefixes):
            raise ExperimentError(f'interface package {package} not installed under '
                                  f'{", ".join(map(str, prefixes))}: run scripts/setup.sh')
    return store


def header_first(store: Typestore, msgtype: str) -> bool:
    """True when the message's first field is a std_msgs/Header (its stamp sits at CDR byte 4)."""
    fields = store.fielddefs[msgtype][1]
    return bool(fields) and fields[0][1][1] == 'std_msgs/msg/Header'


def message_class(msgtype: str) -> type:
    """The generated Python class of 'pkg/msg/Name' (ImportError/AttributeError if absent)."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
