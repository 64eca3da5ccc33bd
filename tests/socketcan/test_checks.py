"""The SocketCAN suite's checks must be able to fail: each is run again on a copy of this run's
outputs with one thing made wrong (a shifted timestamp, a dropped frame, a swapped pair, a
wrong count), and must reject it, naming what it rejected. A frame candump says it lost of
its own (`candump -d`'s DROPCOUNT line) must not be blamed on the rig, and a frame gone
without one must be.

  RIG_SIM_SOCKETCAN_OUT=OUT python3 -m pytest -q tests/socketcan/test_checks.py

OUT is a finished suite's output directory (tests/socketcan/checks.sh runs this after the checks
have passed on it).
"""
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

OUT = pathlib.Path(os.environ.get("RIG_SIM_SOCKETCAN_OUT", "/nonexistent"))
pytestmark = pytest.mark.skipif(not (OUT / "dut").is_dir(),
                                reason="RIG_SIM_SOCKETCAN_OUT names no finished SocketCAN suite")


def run_check(script, directory, *extra):
    r = subprocess.run([sys.executable, f"tests/socketcan/{script}", str(directory), *extra],
                       capture_output=True, text=True)
    return r.returncode, r.stdout + r.stderr


def copy(stage, tmp_path):
    shutil.copytree(OUT / stage, tmp_path / stage, symlinks=True)
    return tmp_path / stage


def frame_lines(lines, ident=None):
    """Indexes of the frame lines (not sentinels, not DROPCOUNT) of a candump log, of `ident`."""
    out = []
    for i, line in enumerate(lines):
        parts = line.split()
        if len(parts) < 3 or not line.startswith("(") or parts[2].startswith("7FE#"):
            continue
        if ident is None or int(parts[2].split("#")[0], 16) == ident:
            out.append(i)
    return out


def edit_log(path, change):
    lines = path.read_text().splitlines()
    lines = change(lines)
    path.write_text("\n".join(lines) + "\n")


def edit_report(directory, change):
    """Loads the stage's report.json, lets `change` alter it in place, writes it back."""
    path = directory / "report.json"
    report = json.loads(path.read_text())
    change(report)
    path.write_text(json.dumps(report))


def drop_at(k, ident=None, say_lost=0):
    """Drops the k-th frame line (of `ident`); with say_lost, a DROPCOUNT line for that many
    takes its place (as candump -d writes it before the next frame it reads)."""
    def change(lines):
        i = frame_lines(lines, ident)[k]
        note = [f"DROPCOUNT: dropped {say_lost} CAN frame{'s' if say_lost > 1 else ''} on 'vcan0' "
                f"socket (total drops {say_lost})"] if say_lost else []
        return lines[:i] + note + lines[i + 1:]
    return change


def shift_at(k, ident, seconds):
    def change(lines):
        i = frame_lines(lines, ident)[k]
        stamp, rest = lines[i].split(" ", 1)
        lines[i] = f"({float(stamp.strip('()')) + seconds:.6f}) {rest}"
        return lines
    return change


def swap_middle(lines):
    idx = frame_lines(lines)
    mid = len(idx) // 2
    for a, b in zip(idx[mid:], idx[mid + 1:]):
        fa, fb = lines[a].split()[2], lines[b].split()[2]
        if fa != fb:
            ta, tb = lines[a].split(" ", 1)[0], lines[b].split(" ", 1)[0]
            lines[a], lines[b] = f"{ta} {lines[b].split(' ', 1)[1]}", f"{tb} {lines[a].split(' ', 1)[1]}"
            return lines
    raise AssertionError("no two different neighbouring frames")


def test_the_unchanged_outputs_pass(tmp_path):
    """The control: the copies pass as the originals did."""
    for stage, script in [("scenario", "scenario_check.py"), ("supervision", "supervision_check.py"),
                          ("reaction", "reaction_check.py"), ("commands", "commands_check.py")]:
        rc, text = run_check(script, copy(stage, tmp_path))
        assert rc == 0, f"{script} on an unchanged copy: {text[-2000:]}"


@pytest.mark.parametrize("mutation, name", [
    (drop_at(2000), "a frame the daemon sent, gone from the bus"),
    (swap_middle, "two frames swapped on the bus"),
    (lambda lines: drop_at(2000, say_lost=1)(drop_at(1000)(lines)), "two gone, candump owning one"),
])
def test_scenario_bus_against_recording_rejects(tmp_path, mutation, name):
    d = copy("scenario", tmp_path)
    edit_log(d / "bus.log", mutation)
    rc, text = run_check("scenario_check.py", d)
    assert rc != 0 and "FAIL the daemon's paced run: candump on vcan0" in text, f"{name}: {text[-1500:]}"


def test_scenario_frame_candump_lost_is_not_the_rigs(tmp_path):
    d = copy("scenario", tmp_path)
    edit_log(d / "bus.log", drop_at(2000, say_lost=1))
    rc, text = run_check("scenario_check.py", d)
    assert rc == 0 and "skip the daemon's paced run" in text and "candump lost 1 frame" in text, text[-1500:]


DRIVE_CMD = 0x310


def test_supervision_rejects_a_shifted_timestamp(tmp_path):
    """The first DRIVE_CMD after the 5-cycle gap, 10 ms earlier on candump's clock: the
    report's longest interval no longer matches candump's."""
    d = copy("supervision", tmp_path)
    lines = (d / "candump.log").read_text().splitlines()
    idx = frame_lines(lines, DRIVE_CMD)
    stamps = [float(lines[i].split()[0].strip("()")) for i in idx]
    # The gap: the longest interval before the DUT's end.
    k = max(range(1, len(stamps)), key=lambda j: stamps[j] - stamps[j - 1])
    edit_log(d / "candump.log", shift_at(k, DRIVE_CMD, -0.010))
    rc, text = run_check("supervision_check.py", d)
    assert rc != 0 and "FAIL period max" in text, text[-2000:]


def test_supervision_rejects_a_dropped_frame(tmp_path):
    d = copy("supervision", tmp_path)
    edit_log(d / "candump.log", drop_at(40, DRIVE_CMD))
    rc, text = run_check("supervision_check.py", d)
    assert rc != 0 and "FAIL the receiver's statuses equal what the DUT sent" in text, text[-2000:]


def test_supervision_rejects_a_wrong_count(tmp_path):
    d = copy("supervision", tmp_path)

    def more_misses(report):
        next(s for s in report["can"]["supervision"] if s["message"] == "DRIVE_CMD")["misses"] += 3

    edit_report(d, more_misses)
    rc, text = run_check("supervision_check.py", d)
    assert rc != 0 and "deadline misses" in text and "FAIL" in text, text[-2000:]


def test_supervision_skips_what_candump_lost(tmp_path):
    d = copy("supervision", tmp_path)
    edit_log(d / "candump.log", drop_at(40, DRIVE_CMD, say_lost=1))
    rc, text = run_check("supervision_check.py", d)
    assert "skip the receiver's statuses equal what the DUT sent" in text, text[-2000:]
    assert "FAIL the receiver's statuses" not in text, text[-2000:]


def test_reaction_rejects_a_shifted_answer(tmp_path):
    """The DUT's first answer 5 ms later on candump's clock: the rig's latency is then shorter
    than the bus's, which cannot be."""
    d = copy("reaction", tmp_path)
    lines = (d / "candump.log").read_text().splitlines()
    # The first DRIVE_CMD that answers (its setpoint below 2.5 m/s) after the clamp closed.
    closed_at = None
    for n, i in enumerate(frame_lines(lines)):
        ident, data = lines[i].split()[2].split("#")
        payload = bytes.fromhex(data)
        if int(ident, 16) == 0x303 and payload[0] & 1:
            closed_at = n
        elif int(ident, 16) == DRIVE_CMD and closed_at is not None \
                and int.from_bytes(payload[2:4], "little") < 2500:
            k = frame_lines(lines, DRIVE_CMD).index(i)
            break
    edit_log(d / "candump.log", shift_at(k, DRIVE_CMD, 0.005))
    rc, text = run_check("reaction_check.py", d)
    assert rc != 0 and "FAIL answer 1: the rig's latency is not shorter than candump's" in text, text[-2000:]


def test_reaction_rejects_a_lost_latency(tmp_path):
    d = copy("reaction", tmp_path)

    def one_latency_fewer(report):
        r = next(x for x in report["can"]["reactions"] if x["name"] == "brake")
        r["latencies_ms"] = r["latencies_ms"][:-1]

    edit_report(d, one_latency_fewer)
    rc, text = run_check("reaction_check.py", d)
    assert rc != 0 and "FAIL" in text and "latencies, candump" in text, text[-2000:]


def test_commands_rejects_a_frame_gone_from_the_bus(tmp_path):
    d = copy("commands", tmp_path)
    edit_log(d / "direct-candump.log", drop_at(300))
    rc, text = run_check("commands_check.py", d)
    assert rc != 0 and "FAIL CAN thread: it sent" in text, text[-2000:]


def test_commands_tells_candumps_loss_apart(tmp_path):
    d = copy("commands", tmp_path)
    edit_log(d / "direct-candump.log", drop_at(300, say_lost=1))
    rc, text = run_check("commands_check.py", d)
    assert rc == 0 and "lost 1 of its own" in text, text[-2000:]


def quiet_frame(path, k, margin=50):
    """The first frame line from the k-th on with no DROPCOUNT line within `margin` lines: a
    frame whose loss nothing candump said can explain."""
    lines = path.read_text().splitlines()
    drops = [i for i, line in enumerate(lines) if line.startswith("DROPCOUNT")]
    frames = frame_lines(lines)
    return next(n for n in range(k, len(frames))
                if all(abs(frames[n] - i) > margin for i in drops))


def test_dut_rejects_a_frame_gone_from_the_bus(tmp_path):
    d = copy("dut", tmp_path)
    edit_log(d / "candump.log", drop_at(quiet_frame(d / "candump.log", 500)))
    rc, text = run_check("dut_check.py", d)
    assert rc != 0 and "not a run of the" in text, text[-2000:]


def test_dut_tells_candumps_loss_apart(tmp_path):
    d = copy("dut", tmp_path)
    edit_log(d / "candump.log", drop_at(500, say_lost=1))
    rc, text = run_check("dut_check.py", d)
    assert rc == 0, text[-2000:]


def test_dut_rejects_a_frame_gone_beside_candumps_loss(tmp_path):
    """A loss candump counted elsewhere in the capture clears no other gap."""
    d = copy("dut", tmp_path)
    k = quiet_frame(d / "candump.log", 500)
    edit_log(d / "candump.log", drop_at(k + 300, say_lost=1))
    edit_log(d / "candump.log", drop_at(k))
    rc, text = run_check("dut_check.py", d)
    assert rc != 0 and "not a run of the" in text, text[-2000:]
