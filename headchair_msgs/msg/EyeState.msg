# One eye centroid in image pixels (x right, y down, origin top-left pixel).

uint8 STATE_LOST=0       # no measurement and no trusted prediction: x, y are NaN
uint8 STATE_MEASURED=1   # Kalman-filtered position updated with a measurement this frame
uint8 STATE_PREDICTED=2  # measurement missing or gated out: Kalman prediction only

float64 x
float64 y
uint8 state
