"""`--record-format mf4` read by asammdf (the independent reader) against the same run's
samples.csv and report: every channel to the bit with its unit and description, the time
master, the file finalised; a run killed with SIGKILL mid-way opens too, to its last write.
The CAN bus logging is checked on a real bus in the SocketCAN suite (tests/socketcan/mf4_check.py)."""

import os
import signal
import subprocess
import time

from mcap_oracle import samples_csv
from mf4_oracle import MDF, STATE_GROUP, check_state, groups
import recording_run
from rigdaemon import binary

def run(tmp_path, *extra):
    return recording_run.run(tmp_path, "mf4", *extra)


def test_mf4_holds_the_run_as_samples_csv_does(tmp_path):
    rec, report, stderr = run(tmp_path, "--record-format", "csv,mf4", "--rate", "10000")
    raw = (rec / "recording.mf4").read_bytes()
    # Finalised: the identification block says MDF 4.10, no unfinalised flags.
    assert raw[:8] == b"MDF     " and raw[8:16] == b"4.10    " and raw[60:62] == b"\0\0", raw[:64]
    mdf = MDF(rec / "recording.mf4")
    # CAN off: the state group alone.
    assert list(groups(mdf)) == [STATE_GROUP]
    g = mdf.groups[0]
    assert g.channel_group.cycles_nr == report["record"]["samples"] == 40_000
    n = check_state(mdf, samples_csv(rec / "samples.csv"))
    assert n == 40_000
    master = mdf.get_master(0)
    assert master[0] == 1e-4 and (master[1:] > master[:-1]).all()
    assert report["record"]["formats"] == ["csv", "mf4"]
    assert "recorder: csv, mf4" in stderr


def test_mf4_alone_writes_no_csv(tmp_path):
    rec, report, _ = run(tmp_path, "--record-format", "mf4")
    assert sorted(p.name for p in rec.iterdir()) == ["CAN-OFF.txt", "recording.mf4"]
    mdf = MDF(rec / "recording.mf4")
    assert len(mdf.get("y_m").samples) == report["record"]["samples"] == 4000


def test_a_run_killed_mid_way_opens_to_its_last_write(tmp_path):
    """SIGKILL at 10 kHz after some seconds: the file is left unfinalised (`UnFinMF `, the flags
    that say the DT length and the cycle counters need updating, both also set at each write);
    asammdf opens it and gives every sample up to the last write, in order, equal to
    samples.csv's rows (docs/scenarios.md)."""
    rec = tmp_path / "rec"
    daemon = subprocess.Popen(
        [binary("rig-sim"), "run", "--no-can", "--clock", "virtual", "--time-scale", "1",
         "--rate", "10000", "--duration", "120", "--speed", "3.2", "--kick-y", "0.001",
         "--instance", f"mf4-kill-{os.getpid()}", "--record", str(rec),
         "--record-format", "csv,mf4"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = rec / "recording.mf4"
    deadline = time.monotonic() + 60
    # Readiness: some seconds of samples written (145 bytes each).
    while not (path.exists() and path.stat().st_size > 3_000_000):
        assert daemon.poll() is None and time.monotonic() < deadline, "the recording never grew"
        time.sleep(0.05)
    daemon.send_signal(signal.SIGKILL)
    daemon.wait(timeout=30)
    raw = path.read_bytes()
    assert raw[:8] == b"UnFinMF " and int.from_bytes(raw[60:62], "little") == 0b101, raw[:64]
    mdf = MDF(path)
    seq = mdf.get("sequence").samples
    assert len(seq) >= 20_000 and (seq == range(1, len(seq) + 1)).all(), len(seq)
    # Whole seconds (a write at each) or whole MiB writes: the last sample a whole record.
    rows = samples_csv(rec / "samples.csv")
    n = check_state(mdf, rows, exact_count=False)
    assert n >= 10_000
    # The unfinalised flags alone carry a reader: the same file with its DT length and cycle
    # counters zeroed (as a writer that never updates them leaves it) gives the same samples.
    raw = bytearray(raw)
    dt = raw.index(b"##DT")
    raw[dt + 8:dt + 16] = (24).to_bytes(8, "little")
    at = 0
    while (at := raw.find(b"##CG", at + 1)) > 0:
        raw[at + 80:at + 88] = bytes(8)
    zeroed = tmp_path / "zeroed.mf4"
    zeroed.write_bytes(raw)
    again = MDF(zeroed).get("sequence").samples
    assert (again == seq).all(), (len(again), len(seq))
    print(f"killed: {len(seq)} samples read back from the unfinalised file")


def test_replay_refuses_an_mdf4_file_by_name(tmp_path):
    rec, _, _ = run(tmp_path, "--record-format", "mf4,mcap")
    proc = subprocess.run([binary("rig-sim"), "replay", str(rec / "recording.mf4"), "--to", "-"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "is an MDF4 file" in proc.stderr, proc.stderr
    # The MCAP file of the same run is read (no CAN in this run: nothing to replay, said so).
    proc = subprocess.run([binary("rig-sim"), "replay", str(rec / "recording.mcap"), "--to", "-"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "no sent frames to replay" in proc.stderr, proc.stderr
