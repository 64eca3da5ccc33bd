"""rigsim.Rig against a real daemon in lockstep at real-time pace."""

import csv
import ctypes
import json
import os
import subprocess
import time
import urllib.request

import numpy as np
import pytest

import rigsim
from rigsim import payloads as p
from rigsim.ipc import open_publish_subscribe, _node

from rigdaemon import binary


def probe_csv(instance, count, path):
    return subprocess.Popen(
        [binary("rig-probe"), "ipc", "--instance", instance, "--csv", str(path), "--count", str(count)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_samples_equal_rig_probe_csv(daemon, tmp_path):
    d = daemon(8)
    out = tmp_path / "probe.csv"
    probe = probe_csv(d.instance, 3000, out)
    rig = rigsim.Rig(d.instance)
    got = list(rig.samples(count=3000))
    assert probe.wait(timeout=60) == 0, probe.stderr.read()
    assert rig.gaps == 0 and rig.received == 3000
    seqs = [s["sequence"] for s in got]
    assert seqs == list(range(seqs[0], seqs[0] + 3000)), "contiguous"
    rows = {int(r["sequence"]): r for r in csv.DictReader(open(out))}
    common = [s for s in got if s["sequence"] in rows]
    assert len(common) >= 2000, f"{len(common)} samples both saw"
    ints = {"sequence", "encoder_count", "laser_counts", "flags", "wall_time_ns"}
    for s in common:
        r = rows[s["sequence"]]
        for column, text in r.items():
            value = int(text) if column in ints else float(text)
            assert s[column] == value, (s["sequence"], column, s[column], text)
    d.finish()


def test_batch_form_is_contiguous_and_matches(daemon):
    d = daemon(6, "--speed", "3.3", "--kick-y", "0.001")
    rig = rigsim.Rig(d.instance)
    got = []
    deadline = time.monotonic() + 60
    while sum(len(b) for b in got) < 2000:
        assert time.monotonic() < deadline, "2000 samples did not come within 60 s"
        b = rig.batch()
        if len(b):
            got.append(b)
    assert all(b.dtype == rigsim.SAMPLE_DTYPE for b in got)
    a = np.concatenate(got)
    assert a["state"].shape[1] == 6
    assert np.all(np.diff(a["sequence"].astype(np.int64)) == 1) and rig.gaps == 0
    # The sample's own arithmetic: sim time = sequence / rate exactly (the daemon's tick count).
    assert np.allclose(a["sim_time_s"], a["sequence"] / 1000.0, rtol=0, atol=1e-12)
    # The laser sees the true y (no fault, within its resolution and noise of the config).
    assert np.max(np.abs(a["state"][:, 0])) > 1e-4, "the wheelset moves"
    assert np.max(np.abs(a["laser_y_m"] - a["state"][:, 0])) < 5e-5
    d.finish()


def wait_setpoint(rig, value, limit=5000):
    for s in rig.samples(count=limit):
        if s["roller_setpoint_m_s"] == value:
            return s
    return None


def test_ctl_and_command_change_the_setpoint(daemon):
    d = daemon(8)
    rig = rigsim.Rig(d.instance)
    answer = rig.ctl("set speed 2.5")
    assert answer.ok and "-> 2.500 m/s" in answer.text, answer
    tick = int(answer.text.split("(tick ")[1].split(")")[0])
    s = wait_setpoint(rig, 2.5)
    assert s is not None and s["sequence"] >= tick
    rig.set_speed(1.25)
    assert wait_setpoint(rig, 1.25) is not None
    bad = rig.ctl("set speed lots")
    assert bad.status == p.BAD_REQUEST and not bad.ok
    refused = rig.ctl("set speed 99")
    assert refused.status in (p.REFUSED, p.BAD_REQUEST) and "99" in refused.text
    rig.close()
    d.finish()


def test_stats_parse(daemon):
    d = daemon(6, "--budget", "wakeup_latency.p99=900ms,compute.max=2s")
    rig = rigsim.Rig(d.instance)
    st = rig.stats(timeout=5)
    assert st is not None
    st2 = rig.stats(timeout=5)
    assert st2["sequence"] > st["sequence"] and st2["ticks"] > st["ticks"]
    # An interval is a second of ticks (it ends at the first tick on or after each whole
    # second: a catch-up step can pass one).
    assert st2["rate_hz"] == 1000 and st2["ticks"] % 1000 < 50
    assert 900 <= st2["interval_ticks"] <= 2100
    wake = st2["since_start"]["wakeup_latency"]
    assert 0 < wake["count"] <= st2["ticks"]
    # One message's counters are of one tick (docs/clients.md): every tick published its
    # sample; each loop wake-up is timed once, a catch-up step runs in another's wake-up, and
    # the first wake-up has no period before it.
    for m in (st, st2):
        assert m["samples_published"] + m["samples_publish_errors"] == m["ticks"], m
        since = m["since_start"]
        assert since["wakeup_latency"]["count"] == m["ticks"] - m["catch_up_steps"], m
        assert since["compute"]["count"] == since["publish"]["count"] == since["wakeup_latency"]["count"]
        assert since["period"]["count"] == since["wakeup_latency"]["count"] - 1
    assert wake["p50_us"] <= wake["p99_us"] <= wake["max_us"]
    # The coarse histogram holds the same wake-ups as the percentiles' histogram.
    assert sum(st2["wakeup_buckets"]) == wake["count"]
    assert 0 < st2["last_interval"]["compute"]["count"] <= st2["interval_ticks"]
    assert st2["flags"]["wall_clock"] is False and st2["flags"]["can_enabled"] is False
    assert st2["can"]["sent"] == 0 and st2["faults"] == []
    assert st2["budgets"] == [
        {"histogram": "wakeup_latency", "quantile": 0.99, "limit_us": 900000.0},
        {"histogram": "compute", "quantile": None, "limit_us": 2000000.0},
    ]
    answer = rig.ctl("fault laser stuck for 3")
    assert answer.ok, answer
    st3 = rig.stats(timeout=5)
    assert [f["label"] for f in st3["faults"]] == ["laser stuck"]
    assert 0 < st3["faults"][0]["remaining_s"] <= 3
    # Without CAN there is no device timing, and the kit says why.
    with pytest.raises(rigsim.RigSimError, match="no device timing from instance .* without CAN"):
        rig.rx_stats(timeout=1)
    d.finish()


def test_layouts_equal_the_daemons():
    out = subprocess.run([binary("rig-sim"), "ipc", "layout", "--json"], capture_output=True, text=True, check=True)
    layouts = json.loads(out.stdout)
    assert layouts["layout_version"] == p.LAYOUT_VERSION
    ours = {t.__name__: t for t in p.ALL}
    assert sorted(ours) == sorted(t["name"] for t in layouts["types"])
    scalar = {"u8": ctypes.c_uint8, "u32": ctypes.c_uint32, "i32": ctypes.c_int32, "u64": ctypes.c_uint64, "f64": ctypes.c_double}
    for t in layouts["types"]:
        cls = ours[t["name"]]
        assert cls.type_name() == t["type_name"]
        assert ctypes.sizeof(cls) == t["size"] and ctypes.alignment(cls) == t["align"], t["name"]
        assert [n for n, _ in cls._fields_] == [f["name"] for f in t["fields"]], t["name"]
        for (name, ctype), f in zip(cls._fields_, t["fields"]):
            element = scalar.get(f["type"]) or ours[f["type"]]
            expected = element if f["count"] == 1 else element * f["count"]
            assert getattr(cls, name).offset == f["offset"], (t["name"], name)
            assert getattr(cls, name).size == f["size"], (t["name"], name)
            assert ctypes.sizeof(ctype) == ctypes.sizeof(expected) and (
                ctype is expected or getattr(ctype, "_type_", None) is getattr(expected, "_type_", None)
            ), (t["name"], name)


def test_constants_equal_the_daemons():
    out = subprocess.run([binary("rig-sim"), "ipc", "layout", "--json"], capture_output=True, text=True, check=True)
    constants = json.loads(out.stdout)["constants"]
    python = {
        "StateSample.flags": lambda n: getattr(p, n),
        "CommandMessage.kind": lambda n: getattr(p, n),
        "ControlResponse.status": lambda n: getattr(p, n),
        "StatsMessage.flags": lambda n: p.STATS_FLAGS[n.lower()],
        "RxMessageStats.flags": lambda n: p.RX_FLAGS[n.lower()],
        "ReactionStats.flags": lambda n: p.RX_FLAGS[n.lower()],
    }
    assert sorted(constants) == sorted(python)
    for field, pairs in constants.items():
        assert pairs, field
        for name, value in pairs:
            assert python[field](name) == value, (field, name)


def test_a_wrong_type_name_or_layout_is_refused(daemon):
    d = daemon(5)

    class NextVersion(p.StateSample):
        TYPE_NAME = "RigSimStateSampleV2"

    class Shorter(ctypes.Structure):
        _fields_ = [("sequence", ctypes.c_uint64), ("sim_time_s", ctypes.c_double)]

        @classmethod
        def type_name(cls):
            return "RigSimStateSampleV1"

    node = _node()
    for wrong in (NextVersion, Shorter):
        with pytest.raises(rigsim.RigSimError, match="another payload than RigSimStateSampleV"):
            open_publish_subscribe(node, d.instance, "state", wrong)
    d.finish()


def test_no_daemon_is_a_clear_error():
    with pytest.raises(rigsim.RigSimError, match="no rig-sim daemon with instance `nobody-here`"):
        rigsim.Rig("nobody-here")


def test_one_sample_schema_everywhere(daemon, tmp_path):
    """samples.csv, rig-probe's CSV, the monitor's download, the kit's dicts and arrays: the
    same columns, every StateSample field (the state by name), rigsim.SAMPLE_FIELDS."""
    fields = list(rigsim.SAMPLE_FIELDS)
    assert len(fields) == len(set(fields)) == 20
    # --record's samples.csv, from a short lockstep run of its own.
    rec = tmp_path / "rec"
    run = subprocess.run(
        [binary("rig-sim"), "run", "--clock", "virtual", "--time-scale", "0", "--duration", "0.01",
         "--no-can", "--instance", f"schema-{os.getpid()}", "--record", str(rec)],
        capture_output=True, text=True, timeout=60,
    )
    assert run.returncode == 0, run.stderr
    with open(rec / "samples.csv") as f:
        assert next(csv.reader(f)) == fields
    d = daemon(20)
    out = tmp_path / "probe.csv"
    probe = probe_csv(d.instance, 50, out)
    assert probe.wait(timeout=60) == 0, probe.stderr.read()
    with open(out) as f:
        assert next(csv.reader(f)) == fields
    rig = rigsim.Rig(d.instance)
    s = next(rig.samples(count=1))
    assert set(fields) <= set(s), set(fields) - set(s)
    time.sleep(0.05)
    a = rig.batch()
    assert len(a) > 0
    assert set(fields) <= set(a.dtype.names), set(fields) - set(a.dtype.names)
    assert (a["y_m"] == a["state"][:, 0]).all() and (a["xi_dot_rad_s"] == a["state"][:, 5]).all()
    rig.close()
    # The monitor's download.
    mon = subprocess.Popen(
        [binary("rig-sim"), "monitor", "--instance", d.instance, "--listen", "127.0.0.1:0", "--duration", "30"],
        stderr=subprocess.PIPE, text=True,
    )
    try:
        port = None
        for line in mon.stderr:
            if "serving http://" in line:
                port = int(line.split("serving http://")[1].split("/")[0].rsplit(":", 1)[1])
                break
        assert port, "the monitor never served"

        deadline = time.monotonic() + 20
        while True:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/samples.csv?seconds=1") as r:
                lines = r.read().decode().splitlines()
            if len(lines) > 1 or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert lines[0].split(",") == fields
        assert len(lines) > 1
    finally:
        mon.kill()
        mon.wait()
    d.finish()
