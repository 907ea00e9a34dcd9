"""A ROS developer's `colcon build` of the same tree succeeds (here: inside the venv)."""
import os
import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[1]
VENV = ROOT / '.venv'
PACKAGES = ['headchair_msgs', 'headchair_common', 'headchair_vision', 'headchair_fusion',
            'headchair_control', 'headchair_driver', 'headchair_sim']


def test_colcon_builds_every_package(tmp_path):
    """colcon finds the seven packages, builds them, installs interfaces and resource markers."""
    env = dict(os.environ, PATH=f'{VENV}/bin:{os.environ["PATH"]}', AMENT_PREFIX_PATH=str(VENV),
               CMAKE_PREFIX_PATH=str(VENV))
    listed = subprocess.run([str(VENV / 'bin' / 'colcon'), 'list', '--names-only',
                             '--base-paths', str(ROOT)],
                            env=env, capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0, listed.stderr
    assert sorted(listed.stdout.split()) == sorted(PACKAGES)
    out = subprocess.run(
        [str(VENV / 'bin' / 'colcon'), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', str(ROOT), '--build-base', str(tmp_path / 'build'),
         '--install-base', str(tmp_path / 'install'),
         '--cmake-args', f'-DPython3_EXECUTABLE={VENV}/bin/python'],
        env=env, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert f'{len(PACKAGES)} packages finished' in out.stdout
    inst = tmp_path / 'install'
    msgs = inst / 'headchair_msgs' / 'share' / 'headchair_msgs'
    assert (msgs / 'msg' / 'HeadAngles.msg').is_file()
    for pkg in PACKAGES[1:]:
        index = inst / pkg / 'share' / 'ament_index' / 'resource_index'
        assert (index / 'packages' / pkg).is_file()
        assert (inst / pkg / 'share' / pkg / 'package.xml').is_file()
