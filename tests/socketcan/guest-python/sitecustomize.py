"""Python in the SocketCAN suite's emulated guest (tests/socketcan/run.sh puts this directory
on PYTHONPATH there, and only there).

python-can imports asammdf at start for its optional MF4 logger, and asammdf imports pandas
and sympy: about 0.8 s natively and 20-40 s per process under the guest's emulated CPU, for a
feature nothing in the guest uses (the recordings' MDF4 files are read by asammdf on the host,
in tests/socketcan/checks.sh). Marking the module absent makes python-can take its own
"asammdf not installed" path; its SocketCAN bus is the same either way."""

import sys

sys.modules.setdefault("asammdf", None)
