# Facial features found on one camera frame (paper section 2.1).

uint8 LOCALIZER_NONE=0   # no face found
uint8 LOCALIZER_SKIN=1   # largest YCbCr skin region (paper)
uint8 LOCALIZER_HAAR=2   # OpenCV Haar cascade fallback

std_msgs/Header header   # stamp and frame_id of the camera frame
bool face_found
uint8 localizer

# Face ellipse from the image moments of the face region (px; orientation in rad,
# angle of the major axis L1 from the image x axis).
float64 ellipse_cx
float64 ellipse_cy
float64 ellipse_l1
float64 ellipse_l2
float64 ellipse_orientation

EyeState left_eye        # the user's left eye (appears on the image's right side)
EyeState right_eye       # the user's right eye

uint32 num_corners       # min-eigenvalue corner points inside the face ellipse
