"""Point the ROS wheels' exported CMake files at this venv's Python and numpy headers.

The ros-jazzy-* wheels were built in a manylinux container and their
``*__rosidl_generator_pyExport.cmake`` files hard-code that container's include
paths (``/opt/python/cp311-cp311/...``). Building a new interface package against
them fails until those paths name this interpreter's headers. Idempotent.
"""
from __future__ import annotations

import pathlib
import re
import sys
import sysconfig

import numpy

_PY_INCLUDE = re.compile(r'/opt/python/cp311-cp311/include/python3\.11')
_NP_INCLUDE = re.compile(r'/opt/python/cp311-cp311/lib/python3\.11/site-packages/numpy/(_core|core)/include')


def fix(venv: pathlib.Path) -> int:
    """Rewrite every exported CMake file under ``venv/share``; return how many changed."""
    py_include = sysconfig.get_paths()['include']
    np_include = numpy.get_include()
    changed = 0
    for path in (venv / 'share').rglob('*.cmake'):
        text = path.read_text()
        if '/opt/python/cp311-cp311' not in text:
            continue
        new = _NP_INCLUDE.sub(np_include, _PY_INCLUDE.sub(py_include, text))
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


if __name__ == '__main__':
    print(f'[setup] patched {fix(pathlib.Path(sys.argv[1]))} exported CMake files', file=sys.stderr)
