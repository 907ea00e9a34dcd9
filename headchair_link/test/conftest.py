"""Emulated computers for the split-graph tests: namespaces made, and always removed, per test."""
from __future__ import annotations

from typing import Iterator

import pytest

from headchair_link.hosts.netns import NamespaceError, Network


@pytest.fixture
def network() -> Iterator[Network]:
    """Camera computer, chair computer and a laptop on one switch; fails (never skips) without."""
    net = Network(['vision', 'chair', 'laptop'])
    try:
        net.open()
    except NamespaceError as exc:
        pytest.fail(f'cannot create network namespaces for the two-computer tests: {exc}')
    try:
        yield net
    finally:
        net.close()
