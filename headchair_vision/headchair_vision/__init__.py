"""Camera sources, face and eye features, homography and optical-flow head pose (paper §2.1-2.2)."""
