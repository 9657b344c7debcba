#!/usr/bin/env python3
"""Reads a tenon run file with the Python `mcap` package (an independent reader) and checks it:

- the `tenon.run` metadata record is there, with the resolved scenario and its digest;
- the message count of every channel equals the run's own `/run/summary` record and the
  MCAP statistics record;
- every channel has a jsonschema schema, and every message (or a sample, with --sample N)
  validates against it.

Exit 0 when everything holds, 1 with a list of problems otherwise.
Usage: check_mcap.py RUN.mcap [--sample N]
"""

import json
import sys
from collections import Counter

import jsonschema
from mcap.reader import make_reader


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = argv[1]
    sample = int(argv[argv.index("--sample") + 1]) if "--sample" in argv else 200
    problems = []
    counts = Counter()
    own_summary = None
    validators = {}
    checked = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        run = metadata.get("tenon.run")
        if run is None:
            problems.append("no tenon.run metadata record")
        else:
            for key in ("scenario_toml", "scenario_digest", "seed", "profile", "rustc", "git_commit", "crates"):
                if not run.get(key):
                    problems.append(f"tenon.run metadata lacks {key}")
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.topic] += 1
            if schema is None or schema.encoding != "jsonschema" or channel.message_encoding != "json":
                problems.append(f"{channel.topic}: expected json + jsonschema")
                continue
            record = json.loads(message.data)
            if channel.topic == "/run/summary":
                own_summary = record["message_counts"]
            if checked[channel.topic] < sample:
                validator = validators.setdefault(schema.id, jsonschema.Draft202012Validator(json.loads(schema.data)))
                for error in validator.iter_errors(record):
                    problems.append(f"{channel.topic} message {counts[channel.topic]}: {error.message}")
                checked[channel.topic] += 1
    if own_summary is None:
        problems.append("no /run/summary record")
    else:
        for topic in sorted(set(own_summary) | set(counts)):
            if own_summary.get(topic) != counts.get(topic):
                problems.append(f"{topic}: tenon counted {own_summary.get(topic)}, the reader found {counts.get(topic)}")
    stats = summary.statistics.channel_message_counts if summary and summary.statistics else {}
    by_id = {cid: ch.topic for cid, ch in (summary.channels.items() if summary else [])}
    for cid, n in stats.items():
        if counts.get(by_id.get(cid)) != n:
            problems.append(f"{by_id.get(cid)}: MCAP statistics say {n}, the reader found {counts.get(by_id.get(cid))}")
    total = sum(counts.values())
    if problems:
        print(f"{path}: {len(problems)} problem(s)")
        for p in problems[:50]:
            print("  " + p)
        return 1
    print(f"{path}: ok: {len(counts)} channels, {total} messages, counts match /run/summary and MCAP statistics, "
          f"{sum(checked.values())} messages validated against their JSON Schemas")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
