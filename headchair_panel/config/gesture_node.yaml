# gesture_node: the user's hands-free arm/disarm gesture. Eyes closed for hold_s with the head
# still arms a calibrated, disabled gate (the head must be at neutral) and disarms an enabled
# one (any pose). Measured on rendered gestures and driving sequences: docs/people.md.
/**/gesture_node:
  ros__parameters:
    hold_s: 1.5                  # s the eyes stay closed (blinks: 0.1-0.4 s); range [0.5, 5]
    show_after_s: 0.5            # s of closure before arming…/disarming… is shown; [0, hold_s)
    still_fraction: 0.03         # face-centre motion allowed, fraction of face size; [0.005, 0.5]
    neutral_tolerance: 0.1047198 # rad (6 deg): arm only from near neutral; [0.01, 0.5]
    pose_max_age_s: 0.6          # s: the open-eye pose before the closure is this fresh; [0.05, 5]
    reopen_s: 0.5                # s of open eyes before the next gesture counts; [0, 5]
    face_gap_s: 0.3              # s without a face tolerated inside a closure; [0, 1]
    far_frames: 3                # frames in a row off the still centre that break it; [1, 30]
