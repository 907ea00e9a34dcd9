"""Authenticated link between the camera computer and the chair computer."""
