#!/usr/bin/env python3
"""Counts the messages the Python `mcap` package can read from a possibly truncated run file
(a killed run's `run.mcap.part`): a linear StreamReader with CRC checks, stopping at the first
record it cannot read. Prints `<messages> <reason it stopped>`; exit 0.
Usage: count_partial.py FILE
"""

import sys

from mcap.records import Message
from mcap.stream_reader import StreamReader


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    messages = 0
    reason = "end of file"
    with open(argv[1], "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Message):
                    messages += 1
        except Exception as e:  # noqa: BLE001 - any reader error marks where the readable part ends
            reason = f"{type(e).__name__}: {e}"
    print(messages, reason)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
