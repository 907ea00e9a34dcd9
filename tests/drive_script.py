"""The rendered drive's script on the clock of a recorded run: one mapping for every test.

camera_node never drops or repeats a rendered frame once its subscribers match, but the recorder
may miss the first few (it matches late on a loaded machine), and a loaded machine publishes the
frames late (the video then runs slower than 30 fps). So the last recorded frame is the script's
last, the k-th from the end is k/30 s before it, and a stamp between frames is interpolated; a
fixed 30 fps clock from either end put the forward drive inside the neutral in clean-clone runs.
"""
from __future__ import annotations

from typing import Callable, List, Tuple

import numpy as np

from headchair_vision.core.sequences import driving_script

FPS = 30.0


def holds() -> List[tuple]:
    """(hold start, hold end, keyframe) of every driving_script segment, s from the first frame."""
    out, t = [], 0.0
    for key in driving_script():
        out.append((t + key.ramp_s, t + key.ramp_s + key.hold_s, key))
        t += key.ramp_s + key.hold_s
    return out


def segment(pred: Callable) -> Tuple[float, float]:
    """(start, end) s of the first hold whose keyframe satisfies ``pred``."""
    return next((a, b) for a, b, k in holds() if pred(k))


SCRIPT_FRAMES = int(round(holds()[-1][1] * FPS))


def script_time(frames: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    """Script seconds of ``stamps`` by the recorded frame stamps (30 fps beyond either end)."""
    frames, stamps = np.asarray(frames, float), np.asarray(stamps, float)
    index = np.arange(SCRIPT_FRAMES - len(frames), SCRIPT_FRAMES) / FPS
    t = np.interp(stamps, frames, index)
    t = np.where(stamps < frames[0], index[0] + stamps - frames[0], t)
    return np.where(stamps > frames[-1], index[-1] + stamps - frames[-1], t)


def driving_window(lag: float = 0.6) -> Tuple[float, float]:
    """(start, end) s: ``lag`` into the forward hold, to the start of the face loss's ramp."""
    start = segment(lambda k: k.pitch_deg > 5)[0] + lag
    end = next((a - k.ramp_s for a, _b, k in holds() if not k.face_visible), None)
    if end is None:
        raise AssertionError('the driving script has no face loss')
    return start, end
