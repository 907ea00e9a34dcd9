"""flake8 and pep257 (pydocstyle) per package, as ament_flake8 / ament_pep257 run in ROS packages.

One configuration for all, in tox.ini: 100 columns, single quotes, Google docstring convention
(missing docstrings are not errors, as in ament_pep257; the style of every docstring is).
"""
from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
TARGETS = sorted(p.name for p in ROOT.glob('headchair_*') if (p / 'package.xml').exists()) + [
    'tests', 'bench', 'conftest.py']


def _run(tool: str, target: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', tool, target], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize('target', TARGETS)
def test_flake8(target: str) -> None:
    """No pycodestyle, pyflakes or quote finding (fix with the line:col each one names)."""
    out = _run('flake8', target)
    assert out.returncode == 0 and not out.stdout, out.stdout + out.stderr


@pytest.mark.parametrize('target', TARGETS)
def test_pep257(target: str) -> None:
    """Every docstring follows the Google convention (pydocstyle)."""
    out = _run('pydocstyle', target)
    assert out.returncode == 0 and not out.stdout, out.stdout + out.stderr


def test_the_linters_find_what_they_should(tmp_path: pathlib.Path) -> None:
    """With the shared configuration, a long line, double quotes and a bad docstring are found."""
    bad = tmp_path / 'bad.py'
    bad.write_text('def f():\n    """Summary without a period\n    running on."""\n'
                   '    return "x" + "' + 'y' * 100 + '"\n')
    cfg = ['--config', str(ROOT / 'tox.ini')]
    flake = subprocess.run([sys.executable, '-m', 'flake8', *cfg, str(bad)], capture_output=True,
                           text=True, timeout=60)
    assert 'E501' in flake.stdout and 'Q000' in flake.stdout
    doc = subprocess.run([sys.executable, '-m', 'pydocstyle', f'--config={ROOT / "tox.ini"}',
                          str(bad)], capture_output=True, text=True, timeout=60)
    assert 'D205' in doc.stdout and 'D415' in doc.stdout
