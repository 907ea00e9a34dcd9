"""Parameter files are addressed per node, and a key no node declares stops that node at start.

rclpy keeps an override the node never declares without a word, so a misspelled gain in a user's
file would leave the default in force while the user believes it changed. Every executable of
the graph refuses to start instead, naming the key and the node.
"""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIN = pathlib.Path(sys.executable).parent   # the venv running the tests, wherever it lives
CONFIGS = sorted(ROOT.glob('headchair_*/config/*.yaml'))
OVERLAYS = {'demo'}   # run.sh overlays: addressed to the nodes they tune


def _start(exe: str, *files: pathlib.Path, extra=()) -> subprocess.CompletedProcess:
    """Start ``exe`` with its own YAML and ``files``; it must exit by itself (timeout: hung)."""
    args = [str(BIN / exe), '--ros-args']
    for f in (ROOT / _package(exe) / 'config' / f'{exe}.yaml', *files):
        args += ['--params-file', str(f)]
    return subprocess.run(args + list(extra), capture_output=True, text=True, timeout=60,
                          env=dict(os.environ))


def _package(exe: str) -> str:
    return next(p.parent.parent.name for p in CONFIGS if p.stem == exe)


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_file_addresses_its_keys_per_node(path: pathlib.Path) -> None:
    """Top keys are /**/<node> (any namespace), never /** alone; a node's file names that node."""
    doc = yaml.safe_load(path.read_text())
    assert doc and all(k.startswith('/**/') and k != '/**/' for k in doc), \
        f'{path.name}: top keys {list(doc)} must be /**/<node name>'
    if path.stem not in OVERLAYS:
        assert list(doc) == [f'/**/{path.stem}'], f'{path.name} must address {path.stem} only'
    for key, value in doc.items():
        assert set(value) == {'ros__parameters'}, f'{path.name}: {key} needs ros__parameters'


@pytest.mark.parametrize('exe, typo', [('kinematic_node', 'alpha_og'),
                                       ('fusion_node', 'gate_sigam')])
def test_a_misspelled_key_stops_the_node_naming_key_and_node(tmp_path, exe, typo) -> None:
    """A typo in a per-node file: exit 1 at start, one line with the key and the node's name."""
    bad = tmp_path / 'user.yaml'
    bad.write_text(f'/**/{exe}:\n  ros__parameters:\n    {typo}: 0.1\n')
    out = _start(exe, bad)
    assert out.returncode == 1, out.stderr[-2000:]
    line = next((ln for ln in out.stderr.splitlines() if typo in ln), '')
    assert f"'{typo}'" in line and f'/{exe}' in line, out.stderr[-2000:]


def test_a_key_for_another_node_under_a_wildcard_stops_the_node_it_reaches(tmp_path) -> None:
    """/** with kinematic_node's calibration_duration reaches dynamic_node, which refuses it."""
    bad = tmp_path / 'everyone.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    calibration_duration: 0.6\n')
    out = _start('dynamic_node', bad)
    assert out.returncode == 1
    assert "'calibration_duration'" in out.stderr and '/dynamic_node' in out.stderr


def test_a_misspelled_dash_p_override_is_refused_too(tmp_path) -> None:
    """-p on the command line is checked the same way (here under a namespace)."""
    out = _start('dynamic_node', extra=['-p', 'k_omgea:=8.0', '-r', '__ns:=/chair1'])
    assert out.returncode == 1
    assert "'k_omgea'" in out.stderr and '/chair1/dynamic_node' in out.stderr
