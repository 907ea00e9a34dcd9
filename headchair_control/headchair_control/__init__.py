"""Head-to-velocity control, inverse-dynamics compensation and the safety gate (paper section 3)."""
