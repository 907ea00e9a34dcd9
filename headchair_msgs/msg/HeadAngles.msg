# Orientation of the user's head, REP 103 units and signs.
#
# alpha: pitch about the camera X axis, > 0 when the head tilts forward (rad).
# beta:  yaw about the vertical axis, > 0 when the user turns the head to their own left (rad).
# gamma: roll about the optical axis (rad).
# An angle whose *_valid flag is false carries no information and must not be used;
# producers set it to NaN as well so that a consumer that forgets the flag fails loudly.

uint8 SOURCE_HOMOGRAPHY=0    # beta_p from the eye centroids (paper Eq. 20-21)
uint8 SOURCE_OPTICAL_FLOW=1  # alpha_f, beta_f, gamma_f from the motion field (paper Eq. 26-27)
uint8 SOURCE_FUSED=2         # decentralized Kalman fusion (paper section 2.3)

std_msgs/Header header       # stamp = stamp of the camera frame the angles were measured on

float64 alpha
float64 beta
float64 gamma

float64 alpha_variance       # rad^2
float64 beta_variance        # rad^2
float64 gamma_variance       # rad^2

bool alpha_valid
bool beta_valid
bool gamma_valid

uint8 source
