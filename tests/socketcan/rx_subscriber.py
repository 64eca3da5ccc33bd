#!/usr/bin/env python3
"""A DAQ-side reader of the device's timing on iceoryx2 (the client kit's Rig.rx_stats), in a
process of its own.

  rx_subscriber.py INSTANCE OUT.json GO

Its imports take long in the emulated VM: it prints "ready" once they are done, waits for the
file GO (the daemon is up), then keeps the newest message until the daemon has gone (none for
5 s) and writes it to OUT.json.
"""
import json
import os
import sys
import time

sys.path.insert(0, "clients/python")
import rigsim  # noqa: E402


def main():
    instance, out, go = sys.argv[1:4]
    print("ready", flush=True)
    while not os.path.exists(go):
        time.sleep(0.01)
    rig = rigsim.Rig(instance, timeout=60)
    newest, got = None, 0
    while True:
        m = rig.rx_stats(timeout=5)
        if m is None:
            break
        newest, got = m, got + 1
    with open(out, "w") as f:
        json.dump(newest, f)
    print(f"rx_subscriber: {got} messages, the last of sequence {newest and newest['sequence']}")


if __name__ == "__main__":
    main()
