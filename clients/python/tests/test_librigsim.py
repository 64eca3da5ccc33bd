"""librigsim (the C library) loaded with ctypes, as MATLAB's loadlibrary or LabVIEW's Call
Library Function Node load it, against a real daemon: batches into the caller's array with
no gap, the control service's answer, a command applied."""

import ctypes
import os
from pathlib import Path

import pytest

from rigsim import payloads as p

from rigdaemon import REPO

RIGSIM_OK, RIGSIM_NONE = 0, 1


def library():
    d = os.environ.get("RIG_SIM_BIN")
    path = (Path(d) if d else REPO / "target" / "release") / "librigsim.so"
    if not path.exists():
        pytest.fail(f"{path} does not exist: `cargo build --release -p librigsim` (tests/run.sh does)")
    lib = ctypes.CDLL(str(path))
    handle = ctypes.c_void_p
    lib.rigsim_open.argtypes = [ctypes.c_char_p, ctypes.c_double, ctypes.POINTER(handle)]
    lib.rigsim_receive_batch.argtypes = [handle, ctypes.POINTER(p.StateSample), ctypes.c_size_t,
                                         ctypes.POINTER(ctypes.c_size_t)]
    lib.rigsim_latest.argtypes = [handle, ctypes.POINTER(p.StateSample), ctypes.c_double]
    lib.rigsim_command.argtypes = [handle, ctypes.c_uint32, ctypes.c_double, ctypes.c_double]
    lib.rigsim_ctl.argtypes = [handle, ctypes.c_char_p, ctypes.c_double, ctypes.POINTER(ctypes.c_uint32),
                               ctypes.c_char_p, ctypes.c_size_t]
    lib.rigsim_counts.argtypes = [handle, ctypes.POINTER(ctypes.c_uint64), ctypes.POINTER(ctypes.c_uint64)]
    lib.rigsim_close.argtypes = [handle]
    lib.rigsim_close.restype = ctypes.c_int
    lib.rigsim_last_error.restype = ctypes.c_char_p
    lib.rigsim_layout_version.restype = ctypes.c_uint32
    return lib


def test_ctypes_reads_commands_and_asks_like_matlab_would(daemon):
    lib = library()
    assert lib.rigsim_layout_version() == p.LAYOUT_VERSION
    d = daemon(20)
    h = ctypes.c_void_p()
    assert lib.rigsim_open(d.instance.encode(), 10.0, ctypes.byref(h)) == RIGSIM_OK, lib.rigsim_last_error()
    buf = (p.StateSample * 500)()
    n = ctypes.c_size_t()
    seqs = []
    while len(seqs) < 2000:
        s = lib.rigsim_receive_batch(h, buf, len(buf), ctypes.byref(n))
        assert s in (RIGSIM_OK, RIGSIM_NONE), lib.rigsim_last_error()
        seqs += [buf[i].sequence for i in range(n.value)]
    assert all(b == a + 1 for a, b in zip(seqs, seqs[1:])), "a gap"
    received, gaps = ctypes.c_uint64(), ctypes.c_uint64()
    lib.rigsim_counts(h, ctypes.byref(received), ctypes.byref(gaps))
    assert (received.value, gaps.value) == (len(seqs), 0)
    status = ctypes.c_uint32(99)
    text = ctypes.create_string_buffer(4096)
    assert lib.rigsim_ctl(h, b"set speed 0.75", 5.0, ctypes.byref(status), text, len(text)) == RIGSIM_OK
    assert status.value == p.DONE, text.value
    assert b"speed setpoint" in text.value, text.value
    assert lib.rigsim_command(h, p.SET_SPEED, 1.5, 0.0) == RIGSIM_OK
    sample = p.StateSample()
    for _ in range(20000):
        assert lib.rigsim_latest(h, ctypes.byref(sample), 5.0) == RIGSIM_OK, lib.rigsim_last_error()
        if sample.roller_setpoint_m_s == 1.5:
            break
    assert sample.roller_setpoint_m_s == 1.5
    # Misuse is an error code and a message, never a crash.
    assert lib.rigsim_command(h, 42, 0.0, 0.0) == -1
    assert b"kind 42" in lib.rigsim_last_error()
    assert lib.rigsim_command(h, p.SET_SPEED, float("nan"), 0.0) == -1
    assert lib.rigsim_receive_batch(None, buf, 1, ctypes.byref(n)) == -1
    assert lib.rigsim_close(h) == RIGSIM_OK
    # A closed handle is a token the table no longer holds: an error, never freed memory.
    assert lib.rigsim_receive(h, ctypes.byref(sample)) == -5, lib.rigsim_last_error()
    assert lib.rigsim_close(h) == -5
    d.finish()
