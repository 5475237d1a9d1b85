"""`sensor_msgs/msg/Imu` orientations through the real binary, on the 4-cable, 6-DOF robot with
swivel pulleys and a platform AHRS (builtin:four_cable_pulleys, docs/real-robots.md):
`cdpm simulate` writes the Imu (decoded here by the official reader), `cdpm fuse` pairs it with
the cable samples as the attitude measurement, scored against the simulation's truth; Imu
messages written by the official writer (mcap-ros2-support), with a mounting rotation and
messages without an orientation; lengths only refused without an attitude sensor."""

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
from scipy.spatial.transform import Rotation

from conftest import REPO, SEP, register_msgdefs, stamp

ROBOT = (REPO / "robots/four_cable_pulleys.toml").read_text()
SIGMA_ATTITUDE = 0.5 * math.pi / 180
# The sensors' errors at the robot file's σ, without constant offsets: what the σ predict.
CLEAN = ["--length-offset", 0, "--angle-offset", 0, "--backlash", 0, "--length-noise", 0.001,
         "--angle-noise", 0.1 * math.pi / 180]

VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
IMU = (
    "# An IMU's orientation, angular velocity and linear acceleration.\n"
    "std_msgs/Header header\n\ngeometry_msgs/Quaternion orientation\n"
    "float64[9] orientation_covariance\n\ngeometry_msgs/Vector3 angular_velocity\n"
    "float64[9] angular_velocity_covariance\n\ngeometry_msgs/Vector3 linear_acceleration\n"
    "float64[9] linear_acceleration_covariance\n"
    f"\n{SEP}\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    f"\n{SEP}\nMSG: geometry_msgs/Vector3\n{VECTOR3}"
    f"\n{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    f"\n{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
)


def read_all(path):
    """{topic: [(schema, message, decoded)]} by the official reader and ROS 2 decoder."""
    factory = DecoderFactory()
    out = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.message_encoding == "cdr":
                decoded = factory.decoder_for("cdr", schema)(message.data)
                out.setdefault(channel.topic, []).append((schema, message, decoded))
    return out


def stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def rotation(q):
    return Rotation.from_quat([q.x, q.y, q.z, q.w])


def truth_of(by_topic):
    """{stamp: true orientation} (the simulation writes the exact orientation)."""
    return {stamp_ns(m): rotation(m.pose.orientation) for *_, m in by_topic["/ground_truth"]}


def orientation_errors(fused, truth, estimator="fusion"):
    """{stamp: angle [rad] between each estimate and the true orientation}."""
    return {stamp_ns(m): (truth[stamp_ns(m)].inv() * rotation(m.pose.pose.orientation)).magnitude()
            for *_, m in fused[f"/cdpm/{estimator}"]}


def rms(values):
    return math.sqrt(np.mean(np.square(list(values))))


def simulate(run_cdpm, robot, path, samples, *extra):
    r = run_cdpm("simulate", "--robot", robot, "-o", path, "--samples", samples, *extra)
    assert r.returncode == 0, r.stderr
    return path


def fuse(run_cdpm, log, robot, out, *extra):
    r = run_cdpm("fuse", log, "--robot", robot, "-o", out, "--report", out.with_suffix(".json"),
                 *extra)
    assert r.returncode == 0, r.stderr
    return read_all(out), json.loads(out.with_suffix(".json").read_text()), r.stderr


def without(text, *keys):
    """The robot file without the lines that set these keys."""
    return "".join(line for line in text.splitlines(keepends=True)
                   if not any(line.startswith(f"{k} =") for k in keys))


def test_simulated_imu_decodes_with_the_sensors_sigma(run_cdpm, tmp_path):
    log = simulate(run_cdpm, "builtin:four_cable_pulleys", tmp_path / "s.mcap", 2000, *CLEAN)
    by_topic = read_all(log)
    imu = by_topic["/imu/data"]
    assert imu[0][0].name == "sensor_msgs/msg/Imu"
    assert 1980 <= len(imu) <= 2000
    truth = truth_of(by_topic)
    # Reading = Q exp(ε) (identity mount): ε = log(Qᵀ R_s), about the platform's axes.
    eps = np.array([(truth[stamp_ns(m)].inv() * rotation(m.orientation)).as_rotvec()
                    for *_, m in imu])
    # 2000 draws: the sample σ is within 3 % (1 standard error) of σ far more often than
    # not; 10 % is over 4 standard errors.
    assert np.abs(eps.std(axis=0) / SIGMA_ATTITUDE - 1).max() < 0.1, np.degrees(eps.std(axis=0))
    assert np.abs(eps.mean(axis=0)).max() < 4 * SIGMA_ATTITUDE / math.sqrt(len(eps))
    m = imu[0][2]
    assert m.orientation_covariance == pytest.approx(
        list(np.diag([SIGMA_ATTITUDE**2] * 3).ravel()), rel=1e-12)
    assert m.angular_velocity_covariance[0] == -1 and m.linear_acceleration_covariance[0] == -1


def test_imu_makes_the_orientation_of_four_cables_as_good_as_its_sigma(run_cdpm, tmp_path):
    """Lengths and swivel angles of 4 cables leave ~1.6° of orientation error
    (docs/real-robots.md); with the Imu, the fused orientation is at least as good as the
    attitude sensor alone, √3 σ rms (3 axes)."""
    log = simulate(run_cdpm, "builtin:four_cable_pulleys", tmp_path / "s.mcap", 1000, *CLEAN)
    truth = truth_of(read_all(log))
    fused, rep, stderr = fuse(run_cdpm, log, "builtin:four_cable_pulleys", tmp_path / "f.mcap")
    with_imu = orientation_errors(fused, truth)
    counts = rep["input_counts"]
    assert counts["imu"]["topic"] == "/imu/data"
    assert counts["imu"]["samples_with_attitude"] >= counts["samples"] - 6
    assert len(with_imu) >= 990

    plain = tmp_path / "plain.toml"
    plain.write_text(without(ROBOT, "attitude", "imu"))
    fused_plain, rep_plain, _ = fuse(run_cdpm, log, plain, tmp_path / "g.mcap")
    without_imu = orientation_errors(fused_plain, truth)
    assert rep_plain["input_counts"]["imu"]["topic"] is None
    assert len(without_imu) >= 990

    bound = math.sqrt(3) * SIGMA_ATTITUDE
    assert rms(with_imu.values()) < 1.1 * bound, math.degrees(rms(with_imu.values()))
    assert rms(without_imu.values()) > 1.5 * bound, math.degrees(rms(without_imu.values()))
    assert rms(without_imu.values()) > 1.8 * rms(with_imu.values())


def test_lengths_only_needs_the_imu(run_cdpm, robot_file, tmp_path):
    """4 length sensors for 6 DOF: refused without an attitude sensor; with the Imu topic
    (and no `attitude` section: the default σ, 0.5°), lengths + attitude are solved; with
    the attitude sensor but no Imu in the log, nothing is solved and the error says why."""
    lengths_only = ROBOT.replace('sensors = ["length", "theta"]', 'sensors = ["length"]')
    log = simulate(run_cdpm, "builtin:four_cable_pulleys", tmp_path / "s.mcap", 300, *CLEAN)
    truth = truth_of(read_all(log))

    refused = robot_file(without(lengths_only, "attitude", "imu"))
    r = run_cdpm("fuse", log, "--robot", refused, "-o", tmp_path / "x.mcap")
    assert r.returncode == 2, r.stderr
    assert "4 measurements for 6 degrees of freedom" in r.stderr, r.stderr
    assert not (tmp_path / "x.mcap").exists()

    imu_only = robot_file(without(lengths_only, "attitude"))
    fused, rep, _ = fuse(run_cdpm, log, imu_only, tmp_path / "f.mcap", "--estimators", "fusion")
    err = orientation_errors(fused, truth)
    assert len(err) >= 290
    # Lengths fix 4 of the 6 directions; the rotation comes from the Imu, ~√3 σ.
    assert rms(err.values()) < 1.2 * math.sqrt(3) * SIGMA_ATTITUDE, math.degrees(rms(err.values()))
    fusion = [e for e in rep["estimators"] if e["estimator"] == "fusion"][0]
    assert fusion["errors"]["raw"]["rms_cm"] < 1.0

    no_imu_log = tmp_path / "n.mcap"
    plain = robot_file(without(ROBOT, "attitude", "imu"))
    simulate(run_cdpm, plain, no_imu_log, 100)
    assert "/imu/data" not in read_all(no_imu_log)
    r = run_cdpm("fuse", no_imu_log, "--robot", robot_file(without(lengths_only, "imu")), "-o",
                 tmp_path / "y.mcap")
    assert r.returncode == 1, r.stderr
    assert "no sample has an attitude reading (0 sensor_msgs/msg/Imu messages on /imu/data)" \
        in r.stderr, r.stderr
    assert not (tmp_path / "y.mcap").exists()


def test_official_imu_messages_with_a_mount_and_without_orientations(run_cdpm, robot_file,
                                                                     tmp_path):
    """A log written by mcap-ros2-support: the simulated cable messages, and an Imu mounted
    turned by M (robot file `mount`) that reads the exact Q M on even samples and carries no
    orientation (covariance[0] = -1, a garbage quaternion) on odd ones, 0.2 ms after the
    cable message (within the pairing tolerance). The even samples' orientation is then far
    better than the odd ones', and the odd ones are no worse than without any Imu."""
    sim = read_all(simulate(run_cdpm, "builtin:four_cable_pulleys", tmp_path / "s.mcap", 400,
                            *CLEAN))
    truth = truth_of(sim)
    mount = Rotation.from_rotvec([0.2, -0.1, 0.7])
    log = tmp_path / "official.mcap"
    with open(log, "wb") as f:
        w = Ros2Writer(f)
        js, ps = register_msgdefs(w)
        imu = w.register_msgdef("sensor_msgs/msg/Imu", IMU)
        for k, ((_, m, msg), (_, mt, gt)) in enumerate(zip(sim["/joint_states"],
                                                           sim["/ground_truth"])):
            w.write_message("/joint_states", js, msg, log_time=m.log_time)
            w.write_message("/ground_truth", ps, gt, log_time=mt.log_time)
            t = stamp_ns(msg) + 200_000
            q = (truth[stamp_ns(msg)] * mount).as_quat()
            cov = [0.0] * 9
            if k % 2:
                q, cov[0] = [0.3, 0.1, 0.2, 0.4], -1.0
            w.write_message("/imu", imu, {
                "header": {"stamp": stamp(t), "frame_id": "imu_link"},
                "orientation": dict(zip("xyzw", map(float, q))),
                "orientation_covariance": cov,
                "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
                "angular_velocity_covariance": [-1.0] + [0.0] * 8,
                "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.81},
                "linear_acceleration_covariance": [0.0] * 9,
            }, log_time=t)
        w.finish()
    mv = ", ".join(repr(float(v)) for v in mount.as_rotvec())
    robot = robot_file(without(ROBOT, "attitude", "imu").replace(
        'model = "spatial_rigid"\n',
        f'model = "spatial_rigid"\nattitude = {{ sigma = {SIGMA_ATTITUDE}, mount = [{mv}] }}\n')
        .replace('[log]\n', '[log]\nimu = "/imu"\n'))
    fused, rep, stderr = fuse(run_cdpm, log, robot, tmp_path / "f.mcap")
    assert "carry no orientation (orientation_covariance[0] = -1): ignored" in stderr, stderr
    n = len(sim["/joint_states"])
    assert rep["input_counts"]["samples"] == n
    counts = rep["input_counts"]["imu"]
    assert (counts["messages"], counts["without_orientation"]) == (n, n // 2)
    # Each sample's only Imu within the tolerance is its own: the even ones have a reading.
    assert counts["samples_with_attitude"] == (n + 1) // 2
    err = orientation_errors(fused, truth)
    stamps = [stamp_ns(m) for *_, m in sim["/joint_states"]]
    even = [err[t] for t in stamps[0::2] if t in err]
    odd = [err[t] for t in stamps[1::2] if t in err]
    # Exact attitude readings: the rotation error is what the cables pull it off, < σ.
    assert rms(even) < SIGMA_ATTITUDE, math.degrees(rms(even))
    # Without the reading, lengths and swivel angles alone: ~1.6° (docs/real-robots.md).
    assert rms(odd) > 2 * rms(even), (math.degrees(rms(odd)), math.degrees(rms(even)))


def test_read_log_gives_the_paired_imu_orientations(run_cdpm, tmp_path):
    """`cdpm.read_log`'s `attitude`: each sample's Imu reading (the rotation of the message
    with the sample's stamp, by the official reader), NaN where the message was lost; fed to
    `Robot.estimate`, the orientation is as good as with `cdpm fuse`."""
    import cdpm

    log = simulate(run_cdpm, "builtin:four_cable_pulleys", tmp_path / "s.mcap", 600, *CLEAN)
    by_topic = read_all(log)
    imu = {stamp_ns(m): rotation(m.orientation) for *_, m in by_topic["/imu/data"]}
    truth = truth_of(by_topic)
    d = cdpm.read_log(log, "builtin:four_cable_pulleys")
    att = d["attitude"]
    n = len(d["times_ns"])
    assert att.shape == (n, 3)
    missing = 0
    for t, a in zip(d["times_ns"], att):
        if int(t) in imu:
            assert (imu[int(t)].inv() * Rotation.from_rotvec(a)).magnitude() < 1e-12
        else:
            assert np.isnan(a).all()
            missing += 1
    assert missing == n - d["counts"]["imu"]["samples_with_attitude"] <= 3
    robot = cdpm.Robot.from_toml(REPO / "robots/four_cable_pulleys.toml")
    x0 = np.array([0.0, 0.0, 0.9, 0.0, 0.0, 0.0])
    est = robot.estimate(d["lengths"], d["angles"], attitude=att, x0=x0, on_error="nan")
    ok = est.converged
    assert ok.sum() >= n - 6
    err = [(truth[int(t)].inv() * Rotation.from_rotvec(p[3:])).magnitude()
           for t, p in zip(d["times_ns"][ok], est.poses[ok])]
    assert rms(err) < 1.1 * math.sqrt(3) * SIGMA_ATTITUDE, math.degrees(rms(err))


def test_a_csv_log_with_attitude_columns_feeds_the_imu(run_cdpm, robot_file, tmp_path):
    """The simulated log as a CSV file (time in ns, lengths, swivel angles, the Imu's
    quaternion as imu_qx … imu_qw): fused with the columns, the orientation is as good as
    from the MCAP log's Imu; without them, as without the Imu."""
    log = simulate(run_cdpm, "builtin:four_cable_pulleys", tmp_path / "s.mcap", 600, *CLEAN)
    by_topic = read_all(log)
    truth = truth_of(by_topic)
    imu = {stamp_ns(m): m.orientation for *_, m in by_topic["/imu/data"]}
    rows = []
    for *_, m in by_topic["/joint_states"]:
        t = stamp_ns(m)
        values = dict(zip(m.name, m.position))
        q = imu.get(t)
        rows.append([t] + [values.get(f"cable{i}_{k}", "") for i in range(1, 5)
                           for k in ("length", "theta")]
                    + ([q.x, q.y, q.z, q.w] if q else ["", "", "", ""]))
    header = ["time"] + [f"cable{i}_{k}" for i in range(1, 5) for k in ("length", "theta")]

    def write(path, with_attitude):
        cols = header + (["imu_qx", "imu_qy", "imu_qz", "imu_qw"] if with_attitude else [])
        with open(path, "w") as f:
            f.write(",".join(cols) + "\n")
            for r in rows:
                f.write(",".join(str(v) for v in r[:len(cols)]) + "\n")
        return path

    robot = robot_file(ROBOT + '\n[log.csv]\ntime_unit = "ns"\n')
    with_cols, _, _ = fuse(run_cdpm, write(tmp_path / "a.csv", True), robot, tmp_path / "a.mcap")
    without_cols, _, _ = fuse(run_cdpm, write(tmp_path / "b.csv", False), robot,
                              tmp_path / "b.mcap")
    assert "/imu/data" in with_cols and "/imu/data" not in without_cols
    a = orientation_errors(with_cols, truth)
    b = orientation_errors(without_cols, truth)
    assert len(a) >= 590 and len(b) >= 590
    bound = math.sqrt(3) * SIGMA_ATTITUDE
    assert rms(a.values()) < 1.1 * bound, math.degrees(rms(a.values()))
    assert rms(b.values()) > 1.5 * bound, math.degrees(rms(b.values()))


def test_live_json_lines_carry_the_attitude(cdpm_bin, tmp_path):
    """`cdpm live` on JSON lines with the simulated lengths, swivel angles and the Imu's
    quaternion as `attitude`: the recorded fused orientation is as good as from the MCAP
    log's Imu; the same lines without `attitude` are as without the Imu; a line whose
    attitude is not a unit quaternion is skipped with its number."""
    import subprocess

    log = tmp_path / "s.mcap"
    r = subprocess.run([str(cdpm_bin), "simulate", "--robot", "builtin:four_cable_pulleys",
                        "-o", str(log), "--samples", "400", *map(str, CLEAN)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    by_topic = read_all(log)
    truth = truth_of(by_topic)
    imu = {stamp_ns(m): m.orientation for *_, m in by_topic["/imu/data"]}

    def lines(with_attitude):
        out = []
        for *_, m in by_topic["/joint_states"]:
            t = stamp_ns(m)
            values = dict(zip(m.name, m.position))
            sample = {"timestamp_ns": t,
                      "lengths": [values.get(f"cable{i}_length") for i in range(1, 5)],
                      "theta": [values.get(f"cable{i}_theta") for i in range(1, 5)]}
            q = imu.get(t)
            if with_attitude and q is not None:
                sample["attitude"] = [q.x, q.y, q.z, q.w]
            out.append(json.dumps(sample))
        return out

    def live(name, text):
        rec = tmp_path / f"{name}.mcap"
        r = subprocess.run([str(cdpm_bin), "live", "--robot", "builtin:four_cable_pulleys",
                            "--bind", "127.0.0.1:0", "--estimators", "fusion", "--record",
                            str(rec)], input="\n".join(text) + "\n", capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        return orientation_errors(read_all(rec), truth), r.stderr

    with_att = lines(True)
    broken = json.loads(with_att[5])
    broken["attitude"] = [0.0, 0.0, 0.0, 2.0]
    a, err = live("a", with_att[:10] + [json.dumps(broken)] + with_att[10:])
    assert "line 11: `attitude` is not a unit quaternion" in err, err
    b, _ = live("b", lines(False))
    assert len(a) >= 395 and len(b) >= 395
    bound = math.sqrt(3) * SIGMA_ATTITUDE
    assert rms(a.values()) < 1.1 * bound, math.degrees(rms(a.values()))
    assert rms(b.values()) > 1.5 * bound, math.degrees(rms(b.values()))
