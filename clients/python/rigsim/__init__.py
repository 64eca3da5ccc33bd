"""rigsim: a DAQ client for the rig-sim hardware-in-the-loop daemon.

- :class:`Rig`: the daemon's iceoryx2 services (samples, statistics, commands, control).
- :class:`CanRig`: its CAN frames on a SocketCAN interface, decoded and encoded with its DBC.
"""

from .can import CanRig
from .errors import RigSimError
from .ipc import Answer, Rig
from .payloads import LAYOUT_VERSION, SAMPLE_DTYPE, SAMPLE_FIELDS

__all__ = ["Answer", "CanRig", "LAYOUT_VERSION", "Rig", "RigSimError", "SAMPLE_DTYPE", "SAMPLE_FIELDS"]
