"""vision_node parameters of the plausibility verdict (core/plausibility.py), from one table."""
from __future__ import annotations

from typing import Callable

from headchair_common.params import descriptor

from .core.plausibility import PlausibilityConfig

# field: (description, low, high); the parameter name is 'plausible_' + field.
_PARAMS = {
    'eye_distance_low': ('eye distance / neutral eye distance / cos(beta_p) below this: '
                         'implausible (a lock on one eye, or on eye and brow)', 0.3, 1.0),
    'eye_distance_high': ('... above this: implausible (the user may lean in by this factor)',
                          1.0, 3.0),
    'max_eye_tilt': ('|vertical / horizontal| offset of the eye pair above this: implausible',
                     0.05, 1.0),
    'max_fit_residual': ('RMS misfit of the two-eye head model / neutral eye distance above this: '
                         'implausible', 0.005, 1.0),
    'max_yaw_deg': ("|beta_p| above this (deg): outside a seated user's turn with both eyes "
                    'visible', 10.0, 90.0),
    'max_pitch_deg': ('|alpha_p| above this (deg): implausible', 10.0, 90.0),
    'max_turn_rate_deg_s': ('beta_p change per second against the last valid estimate above '
                            'this: implausible (faster than a head turns)', 50.0, 2000.0),
    'rate_window_s': ('the turn rate is checked against a valid estimate at most this old (s)',
                      0.05, 5.0),
    'min_rate_interval_s': ('the turn rate divides by at least this interval (s): frames stamped '
                            'milliseconds apart (a starved driver or player delivering them '
                            'bunched) each hold one frame period of motion', 0.0, 0.2),
    'max_flow_disagreement_deg': ('|beta_p - beta_f| or |alpha_p - alpha_f| above this (deg): '
                                  'both invalid, eyes re-acquired (the flow restarted on a beta '
                                  'disagreement)', 1.0, 90.0),
    'max_slide_ratio': ("the face outline's sideways shift / the eyes' above this: a slide of "
                        'the whole head, not a turn (armed once the first turns showed the '
                        'outline stays put)', 0.3, 5.0),
}


def plausibility_config(declare: Callable) -> PlausibilityConfig:
    """Declare the 'plausible_*' parameters (defaults from PlausibilityConfig) and read them."""
    base = PlausibilityConfig()
    values = {}
    for field, (text, low, high) in _PARAMS.items():
        default = float(getattr(base, field))
        values[field] = float(declare(f'plausible_{field}', default,
                                      descriptor(text, low, high)).value)
    return PlausibilityConfig(**values)
