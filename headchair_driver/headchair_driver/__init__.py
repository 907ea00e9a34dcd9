"""Serial-port driver for the wheelchair base: framed protocol, watchdog, reconnection."""
