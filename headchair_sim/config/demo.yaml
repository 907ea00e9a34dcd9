# ./run.sh's auto-enabled recorded inputs only (render, video, folder, or a bag of them; never a
# webcam), given to every node with --params: the rendered driving sequence holds the neutral
# pose for 4 s, and auto-enable must calibrate vision and control inside it (the target: drive
# within 1.5 s of the first neutral frame, bench/auto_enable_delay.py; docs/calibration.md,
# "Demo timing"). Control's still-head
# averaging is shortened from 1.0 s to 0.4 s (12 poses at 30 fps) for this input, where nobody
# sits in a chair; a real user keeps the 1.0 s default of kinematic_node.yaml.
# Keys are addressed per node (/**/NODE: any namespace): a node refuses to start on a key it
# does not declare, so a key meant for one node must not reach the others.
/**/kinematic_node:
  ros__parameters:
    calibration_duration: 0.4    # s
