#!/usr/bin/env python3
"""A device under test on vcan0 (python-can): DRIVE_CMD (tests/data/e2e.dbc) every 20 ms with
+-3 ms of jitter, protected with AUTOSAR E2E Profile 1 by tools/e2e_oracle.py (written from
the specification), asking for 3.0 m/s. Among them one frame with a wrong CRC, one repeated
frame (sent twice), one counter jump of 3 (e2e-max-delta is 2: the frame after the bad CRC is
still OK); then it stops for 5 cycles and resumes. The frames keep to their 20 ms schedule
(a late one is followed by the next on time), but the gap never shrinks: the frame after it is
sent 6 cycles after the frame before it at the earliest (a CI run whose DUT the emulated VM
stalled just before the gap sent the frames around it 65 ms apart).

  supervision_dut.py OUT.json GO   writes what it sent, frame by frame: the kind of each

Its imports take long in the emulated VM: it prints "ready" once they are done, then waits for
the file GO (the daemon is up) before it sends.
"""
import json
import os
import random
import sys
import time

import can

sys.path.insert(0, "tools")
import e2e_oracle  # noqa: E402

CFG = {"data_id": 0x0456, "mode": "alt"}
CYCLE_S = 0.020
JITTER_S = 0.003


def payload(speed_m_s, counter):
    data = bytearray(8)
    data[2:4] = round(speed_m_s / 0.001).to_bytes(2, "little")
    return e2e_oracle.protect("p01", CFG, counter, data)


def main():
    rng = random.Random(24)
    bus = can.Bus(interface="socketcan", channel="vcan0")
    sent, counter = [], 0
    plan = ["ok"] * 120 + ["gap"] * 5 + ["ok"] * 80
    plan[40], plan[41], plan[80] = "error", "repeated", "jump"
    payload(3.0, 0)
    print("ready", flush=True)
    while not os.path.exists(sys.argv[2]):
        time.sleep(0.01)
    due = last_sent = time.monotonic()
    after_gap = False
    for kind in plan:
        due += CYCLE_S
        if kind == "gap":
            after_gap = True
            continue
        if after_gap:
            due, after_gap = max(due, last_sent + 6 * CYCLE_S), False
        time.sleep(max(0.0, due + rng.uniform(-JITTER_S, JITTER_S) - time.monotonic()))
        if kind == "jump":
            counter += 2     # two counter values skipped: WRONG_SEQUENCE
        data = payload(3.0, counter)
        if kind == "error":
            data = bytes([data[0] ^ 0x01]) + data[1:]
        bus.send(can.Message(arbitration_id=0x310, is_extended_id=False, data=data))
        sent.append("ok" if kind == "repeated" else kind)
        if kind == "repeated":
            time.sleep(0.001)
            bus.send(can.Message(arbitration_id=0x310, is_extended_id=False, data=data))
            sent.append("repeated")
        counter += 1
        last_sent = time.monotonic()
    bus.shutdown()
    kinds = ["wrong_sequence" if k == "jump" else k for k in sent]
    with open(sys.argv[1], "w") as f:
        json.dump(kinds, f)
    print(f"supervision_dut: sent {len(kinds)} DRIVE_CMD frames")


if __name__ == "__main__":
    main()
