"""headchair_estimate's offline confirmation: held frames are written once the next one agrees."""
import math

from headchair_vision.core.lookahead import LookaheadConfirmation

NAN = float('nan')


def _row(i, beta_p=NAN):
    return {'frame': i, 'beta_p_deg': beta_p, 'beta_deg': beta_p, 'alpha_deg': NAN,
            'beta_f_deg': NAN}


def test_a_held_frame_is_written_with_its_own_estimate_once_the_next_agrees():
    la = LookaheadConfirmation(agreement_deg=2.0)
    assert la.push(_row(0), (math.radians(5.0), math.radians(-1.0))) == []
    out = la.push(_row(1, 6.0), None)
    assert [r['frame'] for r in out] == [0, 1]
    assert abs(out[0]['beta_p_deg'] - 5.0) < 1e-9 and abs(out[0]['beta_deg'] - 5.0) < 1e-9
    assert abs(out[0]['alpha_deg'] + 1.0) < 1e-9 and math.isnan(out[0]['beta_f_deg'])


def test_a_held_frame_stays_empty_when_the_run_breaks_or_disagrees():
    """Re-entering sideways, two frames passed the verdict at 20° and 6° (yaw 0): neither kept."""
    la = LookaheadConfirmation(agreement_deg=2.0)
    la.push(_row(0), (math.radians(20.4), 0.0))
    out = la.push(_row(1, 6.5), None)
    assert math.isnan(out[0]['beta_p_deg']) and math.isnan(out[0]['beta_deg'])
    assert out[1]['beta_p_deg'] == 6.5
    la.push(_row(2), (math.radians(1.0), 0.0))
    out = la.push(_row(3), None)                       # eyes lost: not confirmed
    assert [r['frame'] for r in out] == [2, 3] and math.isnan(out[0]['beta_p_deg'])


def test_frames_still_held_at_the_end_of_the_input_are_written_empty():
    la = LookaheadConfirmation()
    la.push(_row(7), (0.01, 0.0))
    out = la.flush()
    assert [r['frame'] for r in out] == [7] and math.isnan(out[0]['beta_p_deg'])
    assert la.flush() == []
