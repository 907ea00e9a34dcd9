# vision_node's calibration of its user: the neutral pose beta_p is measured from, the eye
# templates and the head geometry. Published latched (reliable, transient local, depth 1) on
# headchair/vision/calibration at start and whenever it changes, so a recorder or a late
# subscriber gets the current one, and headchair_estimate on a bag reproduces the user's
# estimates instead of guessing a neutral.

std_msgs/Header header        # stamp: the last neutral frame averaged; frame_id: the camera's
bool calibrated               # false: no neutral yet (no beta_p); the fields below are empty

float64[2] right_eye_px       # neutral eye centroids (px): the user's right eye (image left)
float64[2] left_eye_px
float64[9] camera_matrix      # K the neutral was seen with, row-major
float64[] neutral_stamps      # stamps (s) of the frames averaged into the neutral

uint32 template_width         # eye templates: mono8, row-major, template_height x template_width
uint32 template_height
uint8[] right_template
uint8[] left_template

float64 eye_distance          # inter-pupillary distance the geometry is expressed with (m)
float64 pivot_distance        # head rotation centre behind the eyes (m)
string geometry_source        # assumed (configured), turn (calibration turn), refined (offline)
uint32 geometry_frames        # frames of the geometry fit (0 when assumed)
float64[2] turn               # largest yaw (rad) of that turn to each side (+ left, - right)
float64 geometry_residual_px  # RMS image residual of the geometry fit (px)
