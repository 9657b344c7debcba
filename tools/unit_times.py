#!/usr/bin/env python3
"""The work units a run directory holds so far (a running, killed or sharded run's units/), with
each unit's measured wall seconds, and the critical path on 1, 8 and 64 machines over the units
finished so far (the rule of timings.md: unit i of a stage goes to shard i mod N, a stage lasts as
long as its busiest shard, stages run in sequence).

    tools/unit_times.py RUN_DIR
"""
import json
import os
import struct
import sys

STAGES = ["learn", "jtable", "tree", "eval"]
MACHINES = [1, 8, 64]


def unit(path):
    """(header dict, wall seconds) of a complete unit file, or None for anything else."""
    with open(path, "rb") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        if size < 51:
            return None
        f.seek(size - 40)
        header_end, _events, _result, wall_bits, end = struct.unpack("<QQQQ8s", f.read(40))
        if end != b"TENONEND":
            return None
        f.seek(11)
        header = json.loads(f.read(header_end - 11))
        return header, struct.unpack("<d", struct.pack("<Q", wall_bits))[0]


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    units = os.path.join(sys.argv[1], "units")
    totals = [0.0] * len(MACHINES)
    print("| stage | units done | of | unit s (sum) | longest unit s | " + " | ".join(f"N = {n} s" for n in MACHINES) + " |")
    print("| --- | ---: | ---: | ---: | ---: | " + " | ".join("---:" for _ in MACHINES) + " |")
    for stage in STAGES:
        folder = os.path.join(units, stage)
        if not os.path.isdir(folder):
            continue
        done = {}
        total = 0
        for name in sorted(os.listdir(folder)):
            if name.endswith(".unit"):
                got = unit(os.path.join(folder, name))
                if got:
                    header, wall = got
                    done[header["index"]] = wall
                    total = header["units"]
        cells = []
        for k, n in enumerate(MACHINES):
            shards = [0.0] * n
            for i, wall in done.items():
                shards[i % n] += wall
            totals[k] += max(shards)
            cells.append(f"{max(shards):.1f}")
        longest = max(done.values(), default=0.0)
        print(f"| {stage} | {len(done)} | {total} | {sum(done.values()):.1f} | {longest:.1f} | " + " | ".join(cells) + " |")
    print("| stages in sequence (units done) | | | | | " + " | ".join(f"{t:.1f}" for t in totals) + " |")


if __name__ == "__main__":
    main()
