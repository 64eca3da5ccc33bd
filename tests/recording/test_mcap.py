"""`--record-format mcap` read by the `mcap` Python library (the independent reader) against
the same run's samples.csv and report: counts, values to the bit, schemas, log times, chunks
and indexes; and a run killed with SIGKILL mid-way, read as far as it goes."""

import os
import signal
import subprocess
import time
from pathlib import Path

from mcap_oracle import (CAN, EVENTS, STATE, STATS, check_nested, check_row, check_schema,
                         check_state, chunks, read, read_partial, samples_csv)
import recording_run
from rigdaemon import binary

def run(tmp_path, *extra):
    return recording_run.run(tmp_path, "mcap", *extra)


def test_mcap_holds_the_run_as_samples_csv_does(tmp_path):
    rec, report, stderr = run(tmp_path, "--record-format", "csv,mcap", "--rate", "10000")
    summary, messages, schemas = read(rec / "recording.mcap")
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts.get(STATE) == report["record"]["samples"] == 40_000
    assert counts.get(CAN, 0) == report["record"]["frames"]
    assert {c.topic for c in summary.channels.values()} == {STATE, CAN, STATS, EVENTS}
    for m in messages[STATE][:200]:
        check_schema(schemas[STATE], m[1])
    check_state(messages[STATE], samples_csv(rec / "samples.csv"), schemas[STATE])
    # Chunked and indexed (a chunk index per chunk, the message indexes of each), zstd as
    # written; a chunk closes at every whole second of simulated time, so none spans one: every
    # chunk's state and CAN messages lie in one second (a statistics message, at its own time,
    # may come in a later second's chunk).
    chunk_indexes = summary.chunk_indexes
    assert len(chunk_indexes) >= 4
    assert all(ci.compression == "zstd" and ci.message_index_offsets for ci in chunk_indexes)
    seconds = []
    for messages_in_chunk in chunks(rec / "recording.mcap"):
        own = {t // 10**9 for topic, t in messages_in_chunk if topic in (STATE, CAN)}
        assert len(own) <= 1, own
        seconds += own
    assert sorted(set(seconds)) == [0, 1, 2, 3, 4]  # 4.0 s: the last sample
    assert seconds == sorted(seconds)
    assert report["record"]["formats"] == ["csv", "mcap"] and report["record"]["cpu_s"] > 0
    assert "recorder: csv, mcap" in stderr
    assert schemas[EVENTS]["title"] == "foxglove.Log"


def test_mcap_logs_the_scenario_and_the_statistics(tmp_path):
    """The scenario's two actions as foxglove.Log messages at their times (the speed step at 0,
    the kick at 2.0 s), and a statistics message each time the stats service published one:
    sequences from 1 without a gap, ticks and simulated time increasing together, every
    message of its schema, counts the report's."""
    rec, report, stderr = run(tmp_path, "--record-format", "mcap", "--rate", "10000")
    summary, messages, schemas = read(rec / "recording.mcap")
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    events = messages[EVENTS]
    assert counts[EVENTS] == report["record"]["events"] == 2
    for log_time, m, _ in events:
        check_nested(schemas[EVENTS], m)
        assert m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"] == log_time
        assert (m["name"], m["level"]) == ("scenario", 2), m
    assert [(t, m["message"]) for t, m, _ in events] == [
        (0, "speed setpoint 3.2 m/s"), (2 * 10**9, "kick: y 0.001 m, psi 0 rad")]
    stats = messages[STATS]
    assert counts[STATS] == report["record"]["statistics"] >= 1
    assert report["record"]["statistics_lost"] == 0
    assert [m["sequence"] for _, m, _ in stats] == list(range(1, len(stats) + 1))
    last_ticks = 0
    for log_time, m, sequence in stats:
        check_nested(schemas[STATS], m)
        assert sequence == m["sequence"] and m["rate_hz"] == 10_000
        # An interval ends on a whole second of ticks (lockstep has no catch-up steps), and the
        # message is logged at its own simulated time.
        assert m["ticks"] > last_ticks and m["ticks"] % 10_000 == 0, m["ticks"]
        assert m["sim_time_s"] == m["ticks"] / 10_000 and log_time == m["ticks"] * 100_000, m
        assert m["since_start"]["period"]["count"] <= m["ticks"]
        last_ticks = m["ticks"]
    # The last message is the run's end: its four seconds, every tick in the histograms.
    assert last_ticks == report["ticks"] == 40_000, (last_ticks, report["ticks"])
    assert stats[-1][1]["since_start"]["compute"]["count"] == 40_000
    assert f"{report['record']['events']} events, {report['record']['statistics']} statistics" in stderr


def test_mcap_alone_writes_no_csv(tmp_path):
    rec, report, _ = run(tmp_path, "--record-format", "mcap")
    assert sorted(p.name for p in rec.iterdir()) == ["CAN-OFF.txt", "recording.mcap"]
    summary, messages, _ = read(rec / "recording.mcap")
    assert len(messages[STATE]) == report["record"]["samples"] == 4000


def test_unknown_formats_are_refused_by_name(tmp_path):
    for fmt, says in [("json", "must be csv, mcap or mf4"), ("mdf", "must be csv, mcap or mf4")]:
        proc = subprocess.run([binary("rig-sim"), "run", "--no-can", "--duration", "0.01",
                               "--record", str(tmp_path / fmt), "--record-format", fmt],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2 and says in proc.stderr, proc.stderr
        assert not (tmp_path / fmt).exists()


def test_a_run_killed_mid_way_leaves_every_closed_chunk_readable(tmp_path):
    """SIGKILL at 10 kHz after the file has grown by some chunks: the reader gives every message
    of the chunks closed before the kill, in order, each equal to samples.csv's row of the
    same sequence (csv is cut too: compared where both have it), then stops on the cut tail."""
    rec = tmp_path / "rec"
    daemon = subprocess.Popen(
        [binary("rig-sim"), "run", "--no-can", "--clock", "virtual", "--time-scale", "1",
         "--rate", "10000", "--duration", "120", "--speed", "3.2", "--kick-y", "0.001",
         "--instance", f"mcap-kill-{os.getpid()}", "--record", str(rec),
         "--record-format", "csv,mcap"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = rec / "recording.mcap"
    deadline = time.monotonic() + 60
    # Readiness: the file holds some closed chunks (one per simulated second).
    while not (path.exists() and path.stat().st_size > 1_500_000):
        assert daemon.poll() is None and time.monotonic() < deadline, "the recording never grew"
        time.sleep(0.05)
    daemon.send_signal(signal.SIGKILL)
    daemon.wait(timeout=30)
    messages, error = read_partial(path)
    state = messages[STATE]
    assert len(state) >= 2_000, len(state)
    assert [m["sequence"] for _, m, _ in state] == list(range(1, len(state) + 1))
    # What docs/scenarios.md says the reader stops on: the open chunk's unwritten length.
    assert type(error).__name__ == "RecordLengthLimitExceeded", repr(error)
    rows = {r["sequence"]: r for r in samples_csv(rec / "samples.csv")}
    both = [m for _, m, _ in state if str(m["sequence"]) in rows]
    assert len(both) >= 1_000
    integer = {"sequence", "wall_time_ns", "encoder_count", "laser_counts", "flags", "overruns",
               "encoder_index_count"}
    for m in both:
        check_row(m, rows[str(m["sequence"])], integer)
    print(f"killed: {len(state)} state messages read, then {type(error).__name__}: {error}")
