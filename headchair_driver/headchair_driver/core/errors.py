"""Domain error of headchair_driver's core."""


class ProtocolError(ValueError):
    """A frame or payload that does not follow the chair serial protocol (docs/chair.md)."""
