"""The headchair_msgs interfaces carry the contract's fields, importable with no set-up."""
import math
import os
import subprocess
import sys

from headchair_msgs.msg import ChairState, ControlStatus, EyeState, FaceFeatures, HeadAngles


def test_import_needs_no_environment_variables():
    """`python -c 'from headchair_msgs.msg import ...'` works from a bare environment."""
    env = {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/root')}
    out = subprocess.run([sys.executable, '-c',
                          'from headchair_msgs.msg import HeadAngles, FaceFeatures, ChairState; '
                          'print("ok")'],
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'


def test_head_angles_fields_and_sources():
    """HeadAngles: header, three angles in rad, variances, validity per angle, source constants."""
    m = HeadAngles()
    m.alpha, m.beta, m.gamma = 0.1, -0.2, math.nan
    m.alpha_variance, m.beta_variance = 1e-4, 2e-4
    m.alpha_valid, m.beta_valid, m.gamma_valid = True, True, False
    m.source = HeadAngles.SOURCE_FUSED
    assert {HeadAngles.SOURCE_HOMOGRAPHY, HeadAngles.SOURCE_OPTICAL_FLOW,
            HeadAngles.SOURCE_FUSED} == {0, 1, 2}
    assert hasattr(m.header, 'stamp')
    assert not HeadAngles().alpha_valid and not HeadAngles().beta_valid, 'default must be invalid'


def test_face_features_fields():
    """FaceFeatures: face found, ellipse, two eyes (measured/predicted/lost), corners, localizer."""
    m = FaceFeatures()
    for f in ('face_found', 'localizer', 'ellipse_cx', 'ellipse_cy', 'ellipse_l1', 'ellipse_l2',
              'ellipse_orientation', 'left_eye', 'right_eye', 'num_corners', 'header'):
        assert hasattr(m, f), f
    assert isinstance(m.left_eye, EyeState)
    assert m.left_eye.state == EyeState.STATE_LOST, 'a default eye must read as lost'
    assert len({EyeState.STATE_LOST, EyeState.STATE_MEASURED, EyeState.STATE_PREDICTED}) == 3
    assert len({FaceFeatures.LOCALIZER_NONE, FaceFeatures.LOCALIZER_SKIN,
                FaceFeatures.LOCALIZER_HAAR}) == 3


def test_chair_state_and_control_status_fields():
    """ChairState: measured velocities, link state, fault flags; ControlStatus: gate state."""
    c = ChairState(linear_velocity=0.1, angular_velocity=-0.2, link_state=ChairState.LINK_CONNECTED,
                   fault_flags=ChairState.FAULT_CMD_TIMEOUT | ChairState.FAULT_LINK)
    assert c.fault_flags == 3
    flags = [getattr(ChairState, n) for n in dir(ChairState)
             if n.startswith('FAULT_') and n != 'FAULT_NONE']
    assert all(f & (f - 1) == 0 for f in flags), 'fault flags must be distinct bits'
    assert len(set(flags)) == len(flags)
    s = ControlStatus()
    assert s.state == ControlStatus.STATE_UNCALIBRATED, \
        'default gate state must be the no-motion one'
