#!/usr/bin/env python3
"""Runs a command and prints the peak of its private memory (RssAnon from /proc/PID/status,
polled every 20 ms: a memory-mapped input's pages and the page cache do not count), its
wall time and its exit status.

    scripts/peak-rss-anon.py cdpm fuse log.mcap --robot builtin:cogiro -o out.mcap
"""

import subprocess
import sys
import time


def rss_anon_kib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("RssAnon:"):
                    return int(line.split()[1])
    except (FileNotFoundError, ProcessLookupError):
        pass
    return 0


def main():
    start = time.monotonic()
    proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, rss_anon_kib(proc.pid))
        time.sleep(0.02)
    wall = time.monotonic() - start
    print(f"peak RssAnon {peak / 1024:.1f} MiB, wall {wall:.1f} s, exit {proc.returncode}")
    sys.exit(proc.returncode)


if __name__ == "__main__":
    main()
