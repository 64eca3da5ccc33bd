"""What the package raises."""


class RigSimError(Exception):
    """A rig-sim interface could not be used; the message names the service and the cause."""
