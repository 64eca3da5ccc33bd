#!/usr/bin/env python3
"""Test vectors for a DBC, by python cantools: for each message, random physical values
within each signal's range (for a multiplexed message, a random page and its signals),
encoded by cantools, and cantools' own decoding of the bytes. rig-sim's signal codec must
decode the bytes to the same values and encode those values back to the same bytes
(tests/dbc_codec.rs).

usage: dbc_vectors.py FILE.dbc [--count N] [--seed S]   (JSON on stdout)
"""
import argparse
import json
import random

import cantools


def value_for(sig, rng):
    if sig.is_float:
        return rng.uniform(-1e3, 1e3)
    lo = sig.minimum if sig.minimum is not None else sig.offset
    hi = sig.maximum if sig.maximum is not None else sig.offset + sig.scale * (2 ** sig.length - 1)
    raw = rng.randint(round((lo - sig.offset) / sig.scale), round((hi - sig.offset) / sig.scale))
    return raw * sig.scale + sig.offset


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dbc")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    db = cantools.database.load_file(args.dbc)
    out = []
    for m in db.messages:
        vectors = []
        for _ in range(args.count):
            values = {}
            if m.is_multiplexed():
                mux = next(s for s in m.signals if s.is_multiplexer)
                page = rng.choice(sorted({i for s in m.signals for i in (s.multiplexer_ids or [])}))
                values[mux.name] = page
                for s in m.signals:
                    plain = not s.multiplexer_ids and not s.is_multiplexer
                    if plain or (s.multiplexer_ids and page in s.multiplexer_ids):
                        values[s.name] = value_for(s, rng)
            else:
                for s in m.signals:
                    values[s.name] = value_for(s, rng)
            data = m.encode(values, scaling=True, strict=True)
            decoded = m.decode(data, decode_choices=False, scaling=True)
            vectors.append({"data": data.hex(), "decoded": {k: float(v) for k, v in decoded.items()}})
        out.append({"name": m.name, "frame_id": m.frame_id, "extended": m.is_extended_frame,
                    "fd": m.is_fd, "length": m.length, "vectors": vectors})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
