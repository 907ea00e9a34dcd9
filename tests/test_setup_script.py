"""The set-up script: clear message for missing system tools, idempotent second run."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SETUP = ROOT / 'scripts' / 'setup.sh'


def _path_without(tmp_path: pathlib.Path, hidden: set) -> str:
    """A PATH holding every system tool except ``hidden`` (simulates a machine that lacks them)."""
    bindir = tmp_path / 'bin'
    bindir.mkdir()
    for d in ('/usr/local/bin', '/usr/bin', '/bin'):
        for exe in pathlib.Path(d).iterdir():
            link = bindir / exe.name
            if exe.name in hidden or link.exists() or exe.name.startswith('python'):
                continue
            link.symlink_to(exe)
    return str(bindir)


@pytest.mark.parametrize('hidden, named, package', [
    ({'cmake'}, 'cmake', 'cmake'),
    ({'g++'}, 'g++', 'g++'),
])
def test_missing_tool_gives_one_clear_message(tmp_path, hidden, named, package):
    """A missing cmake/g++ stops set-up at once, names the apt-get fix, leaves no complete venv."""
    venv = tmp_path / 'venv'
    env = dict(os.environ, PATH=_path_without(tmp_path, hidden), HEADCHAIR_VENV=str(venv),
               HEADCHAIR_PYTHON=str(ROOT / '.venv' / 'bin' / 'python'))
    out = subprocess.run(['bash', str(SETUP)], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert f'missing system tool: {named}' in out.stderr
    assert 'apt-get install' in out.stderr and package in out.stderr.split('apt-get install -y')[-1]
    assert not (venv / '.headchair-setup-complete').exists()
    assert not (venv / 'bin').exists(), 'nothing may be built before the tool check passes'


def test_missing_python311_is_named(tmp_path):
    """Without python3.11 the message says which package provides it."""
    env = dict(os.environ, PATH=_path_without(tmp_path, set()), HEADCHAIR_VENV=str(tmp_path / 'v'),
               HEADCHAIR_PYTHON='python3.11')
    out = subprocess.run(['bash', str(SETUP)], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert 'missing system tool: python3.11' in out.stderr
    assert 'python3.11-venv' in out.stderr


def test_second_run_is_a_no_op():
    """With nothing changed, set-up only checks its stamp: exit 0, nothing printed or rebuilt."""
    stamp = ROOT / '.venv' / '.headchair-setup-complete'
    before = stamp.stat().st_mtime_ns
    out = subprocess.run(['bash', str(SETUP)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stderr == '' and out.stdout == ''
    assert stamp.stat().st_mtime_ns == before
