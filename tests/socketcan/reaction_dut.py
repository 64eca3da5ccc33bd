#!/usr/bin/env python3
"""A device under test on vcan0 (python-can) that answers the rig: each time RIG_EVENT
(tests/data/e2e.dbc, 0x303) says the clamp closed, it sends DRIVE_CMD asking for 2.0 m/s
(AUTOSAR E2E Profile 1 by tools/e2e_oracle.py) a known delay after the frame's kernel receive
timestamp: 20 ms, then 60 ms, in turn, ANSWERS times; half-way to each, a DRIVE_CMD asking for
3.0 m/s, which is no answer.

  reaction_dut.py OUT.json GO ANSWERS   writes each answer's delay as planned and as sent

Prints "ready" once its imports are done (slow under emulation), waits for the file GO, and
prints "answered N" after each answer (the shell toggles the clamp on it).
"""
import json
import os
import sys
import time

import can

sys.path.insert(0, "tools")
import e2e_oracle  # noqa: E402

CFG = {"data_id": 0x0456, "mode": "alt"}
DELAYS_S = (0.020, 0.060)


def main():
    out, go, answers = sys.argv[1], sys.argv[2], int(sys.argv[3])
    bus = can.Bus(interface="socketcan", channel="vcan0",
                  can_filters=[{"can_id": 0x303, "can_mask": 0x7FF, "extended": False}])
    e2e_oracle.protect("p01", CFG, 0, bytes(8))
    print("ready", flush=True)
    while not os.path.exists(go):
        time.sleep(0.01)
    log, counter, clamp = [], 0, None
    while len(log) < answers:
        msg = bus.recv(timeout=60)
        if msg is None:
            sys.exit("reaction_dut: no RIG_EVENT in 60 s")
        closed = bool(msg.data[0] & 1)
        if closed and clamp is False:
            delay = DELAYS_S[len(log) % 2]
            # First a frame that is no answer (3.0 m/s is not below 2.5), half-way.
            time.sleep(max(0.0, msg.timestamp + delay / 2 - time.time()))
            data = bytearray(8)
            data[2:4] = (3000).to_bytes(2, "little")
            bus.send(can.Message(arbitration_id=0x310, is_extended_id=False,
                                 data=e2e_oracle.protect("p01", CFG, counter, data)))
            counter += 1
            time.sleep(max(0.0, msg.timestamp + delay - time.time()))
            data = bytearray(8)
            data[2:4] = (2000).to_bytes(2, "little")     # 2.0 m/s
            frame = e2e_oracle.protect("p01", CFG, counter, data)
            counter += 1
            bus.send(can.Message(arbitration_id=0x310, is_extended_id=False, data=frame))
            log.append({"stimulus_s": msg.timestamp, "planned_ms": 1e3 * delay,
                        "sent_ms": 1e3 * (time.time() - msg.timestamp)})
            print(f"answered {len(log)}", flush=True)
        clamp = closed
    bus.shutdown()
    with open(out, "w") as f:
        json.dump(log, f)


if __name__ == "__main__":
    main()
