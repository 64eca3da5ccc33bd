"""A transient full disk under a wall-clock `--record-format csv,mcap,mf4` run: a 4 MiB tmpfs
with 3 MB of filler, the filler removed once every file has met the full disk (each file's
first write error is printed, naming it). Each file is then read by its own reader (the csv
module, the mcap package's seeking reader, asammdf) and held to the report: what the file holds
and what the report says it lacks are disjoint and together every sample of the run; the
recording went on after the disk had room (the run's last sample is in every file); MCAP went
on in a numbered next file, each part readable; "lost" is not 0. Needs root (the mount)."""

import csv
import json
import os
import subprocess
import threading
import time

import pytest
from asammdf import MDF
from mcap.reader import make_reader

from rigdaemon import binary

FILES = ("samples.csv", "recording.mcap", "recording.mf4")


@pytest.fixture
def small_disk(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root (CI runs as root)")
    disk = tmp_path / "disk"
    disk.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(disk)], check=True)
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def csv_sequences(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [int(r["sequence"]) for r in rows], {int(r["sequence"]): r["y_m"] for r in rows}


def mcap_sequences(path):
    """The state samples' sequence numbers of one part, by the seeking reader (make_reader on a
    file), in file order."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        return [json.loads(m.data)["sequence"]
                for _, _, m in reader.iter_messages(topics=["/rig/state"], log_time_order=False)]


def mf4_sequences(path):
    mdf = MDF(path)
    return [int(s) for s in mdf.get("sequence").samples]


def expand(ranges):
    out = set()
    for a, b in ranges:
        out.update(range(a, b + 1))
    return out


def test_a_transient_full_disk_is_resumed_and_reported_per_file(small_disk, tmp_path):
    filler = small_disk / "filler"
    filler.write_bytes(b"\0" * 3_000_000)
    rec, report_path = small_disk / "rec", tmp_path / "report.json"
    daemon = subprocess.Popen(
        [binary("rig-sim"), "run", "--no-can", "--duration", "8", "--speed", "3.2",
         "--kick-y", "0.001", "--instance", f"disk-{os.getpid()}", "--record", str(rec),
         "--record-format", "csv,mcap,mf4", "--report-json", str(report_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines, failed = [], set()
    all_failed = threading.Event()

    def read_stderr():
        for line in daemon.stderr:
            lines.append(line)
            for name in FILES:
                if f"cannot write {name}" in line:
                    failed.add(name)
            if failed == set(FILES):
                all_failed.set()
    reader = threading.Thread(target=read_stderr)
    reader.start()
    # Readiness: every file has met the full disk (each says so once), or the run ended.
    while not all_failed.is_set() and daemon.poll() is None:
        all_failed.wait(0.05)
    filler.unlink()
    assert daemon.wait(timeout=60) == 0, "".join(lines)
    reader.join()
    assert failed == set(FILES), f"not every file met the full disk: {failed}\n{''.join(lines)}"
    record = json.loads(report_path.read_text())["record"]
    n = record["samples"]
    assert n == 8000 and record["lost_in_queue"] == 0 and record["sequence_gaps"] == 0, record
    losses = {f["file"]: f for f in record["files"]}
    mcap_parts = ["recording.mcap"] + losses["recording.mcap"]["continued_in"]
    assert len(mcap_parts) >= 2, "MCAP went on in a numbered next file"
    csv_seq, csv_y = csv_sequences(rec / "samples.csv")
    held = {
        "samples.csv": csv_seq,
        "recording.mcap": [s for part in mcap_parts for s in mcap_sequences(rec / part)],
        "recording.mf4": mf4_sequences(rec / "recording.mf4"),
    }
    everything = set(range(1, n + 1))
    for name in FILES:
        seq, loss = held[name], losses[name]
        assert seq == sorted(set(seq)), f"{name}: samples in order, none twice"
        missing = expand(loss["sample_ranges"])
        assert len(missing) == loss["samples_missing"] > 0, (name, loss)
        assert not missing & set(seq), f"{name}: a sample said missing is there"
        assert missing | set(seq) == everything, (
            f"{name}: {len(everything - missing - set(seq))} samples neither held nor said missing")
        assert seq[-1] == n, f"{name}: the recording went on after the fault"
        assert loss["write_errors"] > 0
    # The same samples, where two readers hold them, by value too.
    mdf_y = dict(zip(held["recording.mf4"], MDF(rec / "recording.mf4").get("y_m").samples))
    for s in set(csv_y) & set(mdf_y):
        assert float(csv_y[s]) == float(mdf_y[s]), s
    worst = max(f["samples_missing"] + f["frames_missing"] + f["other_missing"]
                for f in record["files"])
    assert record["lost"] == worst > 0
    text = "".join(lines)
    assert f"lost {worst}," in text and "lost 0," not in text, text
    first, last = losses["samples.csv"]["sample_ranges"][0][0], losses["samples.csv"]["sample_ranges"][0][1]
    # (A run of one sample is printed as the sample alone.)
    first_run = f"{first:,}" if first == last else f"{first:,}..{last:,}"
    assert f"samples.csv: {losses['samples.csv']['samples_missing']:,} samples missing, sequence {first_run}" in text, text
