"""The one error type of headchair_control's core."""


class ControlError(ValueError):
    """Invalid controller configuration or input (the message names the parameter or value)."""
