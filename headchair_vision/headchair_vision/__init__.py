"""Camera sources, face and eye features, homography and optical-flow head pose (paper section 2.1-2.2)."""
