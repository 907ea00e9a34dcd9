"""Simulated wheelchair (paper Eq. 28-29), serial chair emulator and experiment tools."""
