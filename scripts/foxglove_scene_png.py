#!/usr/bin/env python3
"""Draws what docs/foxglove/cdpm-layout.json shows of a fused log: the 3-D scene of one
`/cdpm/scene` message (foxglove.SceneUpdate) beside the three estimators' positions over time
(`/cdpm/<estimator>/foxglove`), every message decoded with Foxglove's published protobuf
classes (foxglove-schemas-protobuf).

Usage: foxglove_scene_png.py FUSED.mcap OUT.png [--time SECONDS]
(needs mcap, foxglove-schemas-protobuf, numpy and matplotlib)
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame  # noqa: E402
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

ESTIMATORS = [("lengths", "-", "#1f77b4"), ("angles", ":", "#ff7f0e"), ("fusion", "--", "#2ca02c")]


def ns(ts):
    return ts.seconds * 10**9 + ts.nanos


def read(path):
    scenes, poses = [], {e: [] for e, _, _ in ESTIMATORS}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if schema is None or channel.message_encoding != "protobuf":
                continue
            if schema.name == "foxglove.SceneUpdate":
                scenes.append(SceneUpdate.FromString(message.data))
            elif schema.name == "foxglove.PoseInFrame":
                est = channel.topic.split("/")[2]
                m = PoseInFrame.FromString(message.data)
                p = m.pose.position
                poses[est].append((ns(m.timestamp), p.x, p.y, p.z))
    return scenes, {e: np.array(v) for e, v in poses.items() if v}


def rotation(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rgb(c):
    return (c.r, c.g, c.b)


def draw_scene(ax, upd):
    ents = {e.id: e for e in upd.entities}
    a = np.array([[s.pose.position.x, s.pose.position.y, s.pose.position.z]
                  for s in ents["anchors"].spheres])
    ax.scatter(a[:, 0], a[:, 1], a[:, 2], s=40, c="#3366e6", depthshade=False, label="anchors")
    if "cables" in ents:
        line = ents["cables"].lines[0]
        for i in range(0, len(line.points), 2):
            p, q = line.points[i], line.points[i + 1]
            ax.plot([p.x, q.x], [p.y, q.y], [p.z, q.z], color=rgb(line.colors[i]), lw=2)
    if "platform" in ents:
        cube = ents["platform"].cubes[0]
        c = np.array([cube.pose.position.x, cube.pose.position.y, cube.pose.position.z])
        r = rotation(cube.pose.orientation)
        h = np.array([cube.size.x, cube.size.y, cube.size.z]) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        pts = c + (corners * h) @ r.T
        for i in range(8):
            for j in range(i + 1, 8):
                if np.sum(corners[i] != corners[j]) == 1:
                    ax.plot(*pts[[i, j]].T, color="0.45", lw=1)
        for arrow in ents["platform"].arrows:
            o = arrow.pose.position
            d = rotation(arrow.pose.orientation)[:, 0] * (arrow.shaft_length + arrow.head_length)
            ax.quiver(o.x, o.y, o.z, *d, color=rgb(arrow.color), lw=2, arrow_length_ratio=0.2)
    if "covariance" in ents:
        s = ents["covariance"].spheres[0]
        c = np.array([s.pose.position.x, s.pose.position.y, s.pose.position.z])
        r = rotation(s.pose.orientation)
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
        e = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], -1)
        e = e * np.array([s.size.x, s.size.y, s.size.z]) / 2 @ r.T + c
        ax.plot_surface(e[..., 0], e[..., 1], e[..., 2], color=rgb(s.color), alpha=0.6, lw=0)
        return max(s.size.x, s.size.y, s.size.z)
    return None


def colour_bar(fig):
    """The cables' colour scale (docs/foxglove/README.md)."""
    ax = fig.add_axes([0.08, 0.1, 0.3, 0.025])
    r = np.linspace(0, 6, 256)
    green, yellow, red = np.array([0.1, 0.8, 0.2]), np.array([1.0, 0.85, 0.0]), np.array([0.9, 0.1, 0.1])
    u = np.minimum(r / 5, 1) * 2
    c = np.where((u <= 1)[:, None], green + (yellow - green) * u[:, None],
                 yellow + (red - yellow) * (u - 1)[:, None])
    ax.imshow(c[None], aspect="auto", extent=[0, 6, 0, 1])
    ax.set_yticks([])
    ax.set_xlabel("cable colour: largest |normalised residual| (σ)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("png")
    ap.add_argument("--time", type=float, default=None,
                    help="seconds after the log's first scene (default: the middle)")
    args = ap.parse_args()
    scenes, poses = read(args.log)
    if not scenes:
        raise SystemExit(f"{args.log}: no /cdpm/scene messages (fuse with --scene-rate > 0)")
    t_first = ns(scenes[0].entities[0].timestamp)
    times = np.array([ns(s.entities[0].timestamp) for s in scenes])
    k = len(scenes) // 2 if args.time is None else int(np.argmin(np.abs(times - t_first - args.time * 1e9)))
    upd = scenes[k]
    fig = plt.figure(figsize=(14, 6.5), dpi=110)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.3, 1], wspace=0.22, hspace=0.4)
    ax = fig.add_subplot(grid[:, 0], projection="3d", computed_zorder=False)
    size = draw_scene(ax, upd)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)", labelpad=-2)
    lo, hi = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()]).T
    ax.set_box_aspect(hi - lo, zoom=1.0)
    ax.zaxis.set_major_locator(MaxNLocator(3))
    ax.view_init(elev=24, azim=-58)
    note = f", 3σ ellipsoid {size * 100:.1f} cm across" if size else ""
    ax.set_title(f"/cdpm/scene at t = {(times[k] - t_first) / 1e9:.2f} s{note}", fontsize=10)
    colour_bar(fig)
    for row, axis in enumerate("xyz"):
        p = fig.add_subplot(grid[row, 1])
        for est, style, colour in ESTIMATORS:
            if est in poses:
                v = poses[est]
                p.plot((v[:, 0] - t_first) / 1e9, v[:, row + 1], style, color=colour, lw=1.2,
                       label=est)
        p.axvline((times[k] - t_first) / 1e9, color="0.5", lw=0.8)
        p.set_ylabel(f"{axis} (m)")
        if row == 0:
            p.legend(loc="upper right", fontsize=8, ncol=3)
            p.set_title("/cdpm/<estimator>/foxglove positions", fontsize=10)
        if row == 2:
            p.set_xlabel("time (s)")
    fig.subplots_adjust(left=0.0, right=0.98, top=0.93, bottom=0.1)
    fig.savefig(args.png)


if __name__ == "__main__":
    main()
