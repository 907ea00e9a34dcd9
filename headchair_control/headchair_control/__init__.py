"""Kinematic head-to-velocity controller, inverse-dynamics compensation and the safety gate (paper section 3)."""
