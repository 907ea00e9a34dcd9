"""Decentralized Kalman fusion of the homography and optical-flow head yaw (paper section 2.3)."""
