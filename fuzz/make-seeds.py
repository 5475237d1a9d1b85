#!/usr/bin/env python3
"""Writes the seed corpora in fuzz/seeds/<target>/ from small files the project writes.

Usage: python3 fuzz/make-seeds.py PATH/TO/cdpm   (needs the `zstd` and `lz4` commands)

Seeds: logs of `cdpm simulate` (CoGiRo, the planar robot, split topics, the JSON channel),
outputs of `cdpm fuse` in each chunk compression, a cut file; the uncompressed records of
their chunks; their JointState and JSON messages; the built-in robot files as TOML and JSON;
CSV logs of the same samples (CoGiRo, and the four-cable robot with its attitude sensor), in
the column layouts that the csv_log target's mode byte selects.
"""

import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
ROBOTS = os.path.join(HERE, "..", "robots")
MAGIC = b"\x89MCAP0\r\n"


def run(*args):
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def records(buf, pos):
    """(opcode, body) of each record from pos to the end of buf."""
    while pos + 9 <= len(buf):
        op = buf[pos]
        (n,) = struct.unpack_from("<Q", buf, pos + 1)
        body = buf[pos + 9 : pos + 9 + n]
        if len(body) < n:
            return
        yield op, body
        pos += 9 + n


def chunk_records(body):
    """The uncompressed records of a chunk record's body."""
    (size,) = struct.unpack_from("<Q", body, 16)
    (clen,) = struct.unpack_from("<I", body, 28)
    compression = body[32 : 32 + clen].decode()
    (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
    data = body[40 + clen : 40 + clen + rlen]
    if compression == "":
        return data
    tool = {"zstd": ["zstd", "-dc"], "lz4": ["lz4", "-dc"]}[compression]
    out = subprocess.run(tool, input=data, check=True, capture_output=True).stdout
    assert len(out) == size
    return out


def messages(chunk):
    """(channel id, data) of each message record among a chunk's records."""
    for op, body in records(chunk, 0):
        if op == 0x05:
            (cid,) = struct.unpack_from("<H", body, 0)
            yield cid, body[22:]


def channels(chunk):
    """Channel id → message encoding, from a chunk's channel records."""
    out = {}
    for op, body in records(chunk, 0):
        if op == 0x04:
            (cid, _sid, tlen) = struct.unpack_from("<HHI", body, 0)
            pos = 8 + tlen
            (elen,) = struct.unpack_from("<I", body, pos)
            out[cid] = body[pos + 4 : pos + 4 + elen].decode()
    return out


def topics(chunk):
    """Channel id → topic, from a chunk's channel records."""
    out = {}
    for op, body in records(chunk, 0):
        if op == 0x04:
            (_cid, _sid, tlen) = struct.unpack_from("<HHI", body, 0)
            out[_cid] = body[8 : 8 + tlen].decode()
    return out


class Cdr:
    """A little-endian CDR reader (alignment from the end of the 4-byte encapsulation)."""

    def __init__(self, data):
        self.data, self.pos = data, 4

    def align(self, n):
        self.pos += (-(self.pos - 4)) % n

    def u32(self):
        self.align(4)
        (v,) = struct.unpack_from("<I", self.data, self.pos)
        self.pos += 4
        return v

    def f64s(self, n):
        self.align(8)
        v = struct.unpack_from(f"<{n}d", self.data, self.pos)
        self.pos += 8 * n
        return list(v)

    def string(self):
        n = self.u32()
        s = self.data[self.pos : self.pos + n - 1].decode()
        self.pos += n
        return s

    def header(self):
        sec, nsec = self.u32(), self.u32()
        self.string()
        return sec * 10**9 + nsec


def csv_rows(buf):
    """Time [ns] → {column: value} of a simulated log: JointState positions by joint name,
    the truth's position and the Imu quaternion under the CSV reader's default names."""
    rows = {}
    for op, body in records(buf, len(MAGIC)):
        if op != 0x06:
            continue
        chunk = chunk_records(body)
        names = topics(chunk)
        for cid, data in messages(chunk):
            topic, r = names.get(cid, ""), Cdr(data)
            t = r.header()
            row = rows.setdefault(t, {})
            if "joint" in topic:
                joints = [r.string() for _ in range(r.u32())]
                row.update(zip(joints, r.f64s(r.u32())))
            elif "imu" in topic:
                row.update(zip(["imu_qx", "imu_qy", "imu_qz", "imu_qw"], r.f64s(4)))
            elif "truth" in topic or "pose" in topic:
                row.update(zip(["truth_x", "truth_y", "truth_z"], r.f64s(3)))
    return rows


def csv_seed(rows, mode):
    """The csv_log target's input: the mode byte, then the rows as CSV in its units."""
    unit = [1e-9, 1e-6, 1e-3, 1.0][mode >> 1 & 3]
    sep = "\t" if mode & 16 else ","
    cols = sorted({c for row in rows.values() for c in row})
    lines = ["# written by make-seeds.py", sep.join(["time"] + cols)]
    for t, row in sorted(rows.items()):
        cells = []
        for c in cols:
            v = row.get(c)
            if v is not None and mode & 8:
                v = v * 1000 if c.endswith("length") or c.startswith("truth") else v * 57.29577951308232
            cells.append("" if v is None else repr(v))
        time = str(t) if mode >> 1 & 3 == 3 else repr(t * unit)
        lines.append(sep.join([time] + cells))
    return bytes([mode]) + ("\n".join(lines) + "\n").encode()


def framed(msgs):
    """The joint_state / json_sample framing: 2-byte length, 1-byte time step, bytes."""
    return b"".join(struct.pack("<HB", len(m), 10) + m for m in msgs)


def main():
    cdpm = os.path.abspath(sys.argv[1])
    seeds = os.path.join(HERE, "seeds")
    shutil.rmtree(seeds, ignore_errors=True)
    dirs = {t: os.path.join(seeds, t) for t in
            ["mcap_file", "mcap_chunk", "joint_state", "json_sample", "robot_file", "csv_log"]}
    for d in dirs.values():
        os.makedirs(d)
    with tempfile.TemporaryDirectory() as tmp:
        logs = {}
        for name, robot, extra in [
            ("cogiro", "builtin:cogiro", []),
            ("planar", "builtin:paper_planar", []),
            ("split", "builtin:cogiro", ["--split-topics"]),
            ("json", "builtin:cogiro", ["--json"]),
            ("four", "builtin:four_cable_pulleys", []),
        ]:
            path = os.path.join(tmp, name + ".mcap")
            run(cdpm, "simulate", "--robot", robot, "-o", path, "--samples", "6", *extra)
            logs[name] = path
        for comp in ["zstd", "lz4", "none"]:
            path = os.path.join(tmp, "fused-" + comp + ".mcap")
            run(cdpm, "fuse", logs["planar"], "--robot", "builtin:paper_planar", "-o", path,
                "--compression", comp, "-q")
            logs["fused-" + comp] = path
        for name, robot_bit, modes in [("cogiro", 0, [0, 2, 14, 22]), ("four", 1, [0, 6])]:
            with open(logs[name], "rb") as f:
                rows = csv_rows(f.read())
            for mode in modes:
                with open(os.path.join(dirs["csv_log"], f"{name}-{mode | robot_bit}.csv"), "wb") as f:
                    f.write(csv_seed(rows, mode | robot_bit))
        for name, path in logs.items():
            if name == "four":
                continue
            with open(path, "rb") as f:
                buf = f.read()
            shutil.copy(path, os.path.join(dirs["mcap_file"], name + ".mcap"))
            if name == "cogiro":
                with open(os.path.join(dirs["mcap_file"], "cut.mcap"), "wb") as f:
                    f.write(buf[: len(buf) * 2 // 3])
            for i, (op, body) in enumerate(records(buf, len(MAGIC))):
                if op != 0x06:
                    continue
                chunk = chunk_records(body)
                # The mode byte of the mcap_chunk target: stored, or zstd / lz4 by the
                # harness, as the chunk was in its file.
                mode = {"fused-zstd": b"\x01", "fused-lz4": b"\x02"}.get(name, b"\x00")
                with open(os.path.join(dirs["mcap_chunk"], f"{name}-{i}"), "wb") as f:
                    f.write(mode + chunk)
                enc = channels(chunk)
                by_enc = {"cdr": [], "json": []}
                for cid, data in messages(chunk):
                    if enc.get(cid) in by_enc and len(by_enc[enc[cid]]) < 4:
                        by_enc[enc[cid]].append(data)
                for e, target in [("cdr", "joint_state"), ("json", "json_sample")]:
                    if by_enc[e] and name in ["cogiro", "planar", "split", "json"]:
                        with open(os.path.join(dirs[target], f"{name}-{i}"), "wb") as f:
                            f.write(framed(by_enc[e]))
    for name in sorted(os.listdir(ROBOTS)):
        with open(os.path.join(ROBOTS, name), "rb") as f:
            text = f.read()
        stem = os.path.splitext(name)[0]
        with open(os.path.join(dirs["robot_file"], stem + ".toml"), "wb") as f:
            f.write(b"\x00" + text)
        as_json = json.dumps(tomllib.loads(text.decode()), indent=1).encode()
        with open(os.path.join(dirs["robot_file"], stem + ".json"), "wb") as f:
            f.write(b"\x01" + as_json)


if __name__ == "__main__":
    main()
