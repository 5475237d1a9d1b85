#!/usr/bin/env python3
"""Replays the cdpm.CableSample messages of an MCAP log (e.g. `cdpm simulate --json`) as JSON
lines on stdout, paced by their timestamps, for `cdpm live`:

    cdpm simulate --robot builtin:cogiro --json --samples 3000 -o sim.mcap
    python3 scripts/live_replay.py sim.mcap | cdpm live --robot builtin:cogiro

Usage: live_replay.py LOG.mcap [--speed X] [--udp HOST:PORT]
--speed 2 replays twice as fast, --speed 0 as fast as the pipe takes them; --udp sends one
datagram per sample instead of printing. Needs the `mcap` package.
"""

import argparse
import json
import socket
import sys
import time

from mcap.reader import make_reader


def samples(path):
    """(timestamp_ns, line) of every cdpm.CableSample message, in log-time order."""
    with open(path, "rb") as f:
        for schema, _channel, message in make_reader(f).iter_messages(log_time_order=True):
            if schema is None or schema.name != "cdpm.CableSample":
                continue
            j = json.loads(message.data)
            yield j.get("timestamp_ns", message.log_time), json.dumps(j)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--udp", metavar="HOST:PORT")
    args = ap.parse_args()
    if args.udp:
        host, port = args.udp.rsplit(":", 1)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

        def send(line):
            sock.sendto(line.encode(), (host, int(port)))
    else:
        def send(line):
            sys.stdout.write(line + "\n")
            sys.stdout.flush()
    start = first = None
    sent = 0
    for t, line in samples(args.log):
        if args.speed > 0:
            if first is None:
                first, start = t, time.perf_counter()
            due = start + (t - first) / 1e9 / args.speed
            pause = due - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
        send(line)
        sent += 1
    if sent == 0:
        sys.exit(f"{args.log}: no cdpm.CableSample message (simulate with --json)")


if __name__ == "__main__":
    try:
        main()
    except BrokenPipeError:
        sys.exit(0)
