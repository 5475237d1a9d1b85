#!/usr/bin/env python3
"""A minimal Foxglove WebSocket client for `cdpm live`: subscribes to every channel it
advertises and, when the server closes (or after --seconds), prints the messages received
per topic. A check that a server is serving, and a client's load for measurements.

Usage: live_client.py ws://127.0.0.1:8765 [--seconds S]   (needs the `websockets` package)
"""

import argparse
import asyncio
import json
from collections import Counter

from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed


async def run(url, seconds):
    counts, topics = Counter(), {}
    async with connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        async def receive():
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get("op") == "advertise":
                        subs = []
                        for ch in msg["channels"]:
                            sub = len(topics) + 1
                            topics[sub] = ch["topic"]
                            subs.append({"id": sub, "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame[0] == 0x01:  # message data: opcode, subscription id, log time
                    counts[topics[int.from_bytes(frame[1:5], "little")]] += 1
        try:
            await asyncio.wait_for(receive(), seconds)
        except (asyncio.TimeoutError, ConnectionClosed):
            pass
    for topic, n in sorted(counts.items()):
        print(f"{n:8d}  {topic}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("url")
    ap.add_argument("--seconds", type=float, default=None)
    args = ap.parse_args()
    asyncio.run(run(args.url, args.seconds))


if __name__ == "__main__":
    main()
