use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cdpm_analysis::robot_file::TimeUnit;

use super::parse_time;
use crate::error::LogError;
use crate::fuse::{FuseArgs, fuse};
use crate::log_samples::{LogQuery, LogSamples, read_samples};
use crate::robot;
use crate::simulate::{SimulateArgs, simulate};

#[test]
fn times_are_converted_exactly() {
    let t = |s: &str, u| parse_time(s.as_bytes(), u);
    assert_eq!(
        t("1734567890.123456789", TimeUnit::S),
        Ok(1_734_567_890_123_456_789)
    );
    assert_eq!(t(" 12.5 ", TimeUnit::S), Ok(12_500_000_000));
    assert_eq!(t(".25", TimeUnit::Ms), Ok(250_000));
    assert_eq!(t("7", TimeUnit::Us), Ok(7_000));
    assert_eq!(
        t("1734567890123456789", TimeUnit::Ns),
        Ok(1_734_567_890_123_456_789)
    );
    // Digits below a nanosecond are dropped, not rounded into a wrong one.
    assert_eq!(t("0.0000000019", TimeUnit::S), Ok(1));
    assert_eq!(t("1.5e3", TimeUnit::S), Ok(1_500_000_000_000));
    assert_eq!(t("+3", TimeUnit::S), Ok(3_000_000_000));
    for bad in ["", "-1", "abc", ".", "1.2.3", "1,5", "nan", "-1e3", "1e30"] {
        assert!(t(bad, TimeUnit::S).is_err(), "{bad:?}");
    }
    assert!(t("99999999999999", TimeUnit::S).is_err(), "beyond u64 ns");
}

/// `samples` of the CoGiRo robot simulated to an MCAP log, and read back.
fn simulated(dir: &Path, samples: u64) -> (PathBuf, LogSamples) {
    let spec = "builtin:cogiro";
    let robot = robot::load(Path::new(spec)).unwrap();
    let sim = dir.join("sim.mcap");
    let args = SimulateArgs {
        seed: 11,
        samples,
        period: 10.0,
        ..SimulateArgs::new(spec, sim.clone())
    };
    simulate(&args, &robot).unwrap();
    let read = read_samples(&sim, robot.description(), &LogQuery::default()).unwrap();
    (sim, read)
}

/// The samples as a CSV log: time in seconds, the joint-name columns, the ground truth;
/// `scale` multiplies lengths and angles (units), `extra` adds an unused text column.
fn write_csv(path: &Path, s: &LogSamples, scale: [f64; 2], delimiter: char) {
    let d = delimiter;
    let mut text = format!("time{d}note");
    for i in 1..=s.cables {
        for m in ["length", "theta", "phi"] {
            write!(text, "{d}cable{i}_{m}").unwrap();
        }
    }
    writeln!(text, "{d}truth_x{d}truth_y{d}truth_z").unwrap();
    for k in 0..s.samples() {
        let t = s.times_ns[k];
        write!(
            text,
            "{}.{:09}{d}free text",
            t / 1_000_000_000,
            t % 1_000_000_000
        )
        .unwrap();
        for (j, v) in s.values[k * 3 * s.cables..(k + 1) * 3 * s.cables]
            .iter()
            .enumerate()
        {
            let v = v * if j % 3 == 0 { scale[0] } else { scale[1] };
            if v.is_finite() {
                write!(text, "{d}{v}").unwrap();
            } else {
                write!(text, "{d}").unwrap();
            }
        }
        for v in &s.truth[3 * k..3 * k + 3] {
            write!(text, "{d}{}", v * scale[0]).unwrap();
        }
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

fn robot_with_csv(dir: &Path, csv_section: &str) -> PathBuf {
    let robot = robot::load(Path::new("builtin:cogiro")).unwrap();
    let mut text = toml::to_string(robot.description()).unwrap();
    text.push_str("\n[log.csv]\n");
    text.push_str(csv_section);
    let path = dir.join("robot.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_csv_log_reads_as_its_mcap_and_fuses_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, read) = simulated(dir.path(), 200);
    let csv = dir.path().join("log.csv");
    write_csv(&csv, &read, [1.0, 1.0], ',');
    let robot = robot::load(Path::new("builtin:cogiro")).unwrap();
    let from_csv = read_samples(&csv, robot.description(), &LogQuery::default()).unwrap();
    assert_eq!(from_csv.times_ns, read.times_ns);
    let same = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
    };
    assert!(same(&from_csv.values, &read.values), "values differ");
    assert!(same(&from_csv.truth, &read.truth), "truth differs");
    assert!(from_csv.warnings.is_empty(), "{:?}", from_csv.warnings);

    // Fused from the CSV, the estimates are those of the MCAP log.
    let fused = |input: PathBuf, name: &str| {
        let args = FuseArgs {
            quiet: true,
            ..FuseArgs::new(input, "builtin:cogiro".into(), dir.path().join(name))
        };
        fuse(&args, &robot).unwrap()
    };
    let a = fused(sim, "a.mcap");
    let b = fused(csv, "b.mcap");
    assert_eq!(a.input_counts.samples, b.input_counts.samples);
    assert_eq!(b.ground_truth_matched, 200);
    for (x, y) in a.estimators.iter().zip(&b.estimators) {
        assert_eq!(x.converged, y.converged);
        let (ex, ey) = (x.errors.as_ref().unwrap(), y.errors.as_ref().unwrap());
        assert_eq!(ex.raw.rms_cm, ey.raw.rms_cm, "{:?}", x.estimator);
    }
    // The output holds the CSV's samples, as JointState, read by the official reader.
    let bytes = std::fs::read(dir.path().join("b.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    let joint_states = summary
        .channels
        .values()
        .find(|c| c.topic == "/joint_states")
        .unwrap();
    assert_eq!(stats.channel_message_counts[&joint_states.id], 200);
}

#[test]
fn units_delimiters_and_bad_rows() {
    let dir = tempfile::tempdir().unwrap();
    let (_, read) = simulated(dir.path(), 40);
    let csv = dir.path().join("log.tsv");
    write_csv(&csv, &read, [1e3, 180.0 / std::f64::consts::PI], '\t');
    // Damage: a comment, a short row, a row without a time, a text cell.
    let mut lines: Vec<String> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    lines.insert(1, "# exported by a test".into());
    lines[5] = "1.0\tshort".into();
    let mut no_time: Vec<&str> = lines[6].split('\t').collect();
    no_time[0] = "";
    lines[6] = no_time.join("\t");
    let mut text_cell: Vec<String> = lines[7].split('\t').map(String::from).collect();
    text_cell[2] = "ERR".into();
    lines[7] = text_cell.join("\t");
    std::fs::write(&csv, lines.join("\n")).unwrap();
    let robot_file = robot_with_csv(
        dir.path(),
        "length_unit = \"mm\"\nangle_unit = \"deg\"\ndelimiter = \"\\t\"\n",
    );
    let robot = robot::load(&robot_file).unwrap();
    let got = read_samples(&csv, robot.description(), &LogQuery::default()).unwrap();
    assert_eq!(got.samples(), 38, "two rows skipped");
    // Units: within rounding of the decimal text, the values of the MCAP log.
    let (m, kept) = (3 * read.cables, [0, 1, 2, 5, 6]);
    for (j, &k) in kept.iter().enumerate() {
        for s in 0..m {
            let (a, b) = (got.values[j * m + s], read.values[k * m + s]);
            if j == 3 && s == 0 {
                assert!(a.is_nan(), "the text cell is missing");
            } else {
                let same = (a - b).abs() < 1e-12 || (a.is_nan() && b.is_nan());
                assert!(same, "sample {k} slot {s}: {a} vs {b}");
            }
        }
    }
    let w = got.warnings.join("\n");
    assert!(
        w.contains("skipped 2 of 40 rows") && w.contains("line 6"),
        "{w}"
    );
    assert!(
        w.contains("1 cells are not numbers") && w.contains("cable1_length"),
        "{w}"
    );
    assert!(w.contains("\"ERR\""), "{w}");
}

#[test]
fn a_header_without_what_is_needed_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let robot = robot::load(Path::new("builtin:cogiro")).unwrap();
    let desc = robot.description();
    let csv = dir.path().join("log.csv");
    let read = |text: &str| {
        std::fs::write(&csv, text).unwrap();
        read_samples(&csv, desc, &LogQuery::default())
            .err()
            .unwrap()
    };
    let e = read("t,cable1_length\n0.0,1.0\n");
    assert!(matches!(e, LogError::Csv { line: Some(1), .. }), "{e}");
    assert!(e.to_string().contains("no time column \"time\""), "{e}");
    assert!(
        e.to_string().contains("the header has: t, cable1_length"),
        "{e}"
    );
    let e = read("time,winch_1,winch_2\n0.0,1.0,2.0\n");
    assert!(matches!(e, LogError::NoMeasurements { .. }), "{e}");
    assert!(
        e.to_string().contains("cable1_length") && e.to_string().contains("winch_1"),
        "{e}"
    );
    let e = read("time,cable1_length,cable1_length\n0.0,1.0,2.0\n");
    assert!(e.to_string().contains("appears twice"), "{e}");
    let e = read("");
    assert!(
        matches!(e, LogError::Csv { .. } | LogError::NoMeasurements { .. }),
        "{e}"
    );
    let missing = dir.path().join("nope.csv");
    let e = read_samples(&missing, desc, &LogQuery::default())
        .err()
        .unwrap();
    assert!(matches!(e, LogError::Csv { line: None, .. }), "{e}");
}

#[test]
fn fuse_writes_csv_with_the_poses_of_the_mcap_output() {
    let dir = tempfile::tempdir().unwrap();
    let (_, read) = simulated(dir.path(), 120);
    let csv = dir.path().join("log.csv");
    write_csv(&csv, &read, [1.0, 1.0], ',');
    let robot = robot::load(Path::new("builtin:cogiro")).unwrap();
    let run = |name: &str| {
        let args = FuseArgs {
            quiet: true,
            ..FuseArgs::new(csv.clone(), "builtin:cogiro".into(), dir.path().join(name))
        };
        fuse(&args, &robot).unwrap()
    };
    let a = run("fused.mcap");
    let b = run("fused.csv");
    assert_eq!(b.output, dir.path().join("fused.csv").display().to_string());
    assert_eq!(a.estimators.len(), b.estimators.len());
    // Nothing else is left in the folder: no MCAP beside the CSV, no temporary.
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["fused.csv", "fused.mcap", "log.csv", "sim.mcap"]);

    // The MCAP's poses, read with the official reader and decoded as ROS 2 messages.
    let bytes = std::fs::read(dir.path().join("fused.mcap")).unwrap();
    let mut mcap_poses: std::collections::HashMap<String, Vec<(u64, [f64; 7], f64)>> =
        Default::default();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let topic = &msg.channel.topic;
        if msg.channel.message_encoding != "cdr" || topic.matches('/').count() != 2 {
            continue;
        }
        let Some(est) = topic.strip_prefix("/cdpm/") else {
            continue;
        };
        let p: crate::ros2::PoseWithCovarianceStamped = crate::ros2::decode(&msg.data).unwrap();
        let (pos, q) = (p.pose.pose.position, p.pose.pose.orientation);
        let t = p.header.stamp.to_nanos().unwrap();
        let row = [pos.x, pos.y, pos.z, q.x, q.y, q.z, q.w];
        let sd_x = p.pose.covariance[0].sqrt();
        mcap_poses
            .entry(est.to_string())
            .or_default()
            .push((t, row, sd_x));
    }
    let mut reader = csv::Reader::from_path(dir.path().join("fused.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len() as u64, b.input_counts.samples);
    assert_eq!(header.len(), 1 + 16 * b.estimators.len());
    for e in &b.estimators {
        let name = e.estimator.name();
        let poses = &mcap_poses[name];
        let written: Vec<&csv::StringRecord> = rows
            .iter()
            .filter(|r| !r[col(&format!("{name}_x"))].is_empty())
            .collect();
        assert_eq!(written.len(), poses.len(), "{name}");
        for (r, (t, pose, sd_x)) in written.iter().zip(poses) {
            let time = super::parse_time(r[0].as_bytes(), TimeUnit::S).unwrap();
            assert_eq!(time, *t);
            for (c, v) in ["x", "y", "z", "qx", "qy", "qz", "qw"].iter().zip(pose) {
                let got: f64 = r[col(&format!("{name}_{c}"))].parse().unwrap();
                assert_eq!(got, *v, "{name}_{c}");
            }
            let got: f64 = r[col(&format!("{name}_sd_x"))].parse().unwrap();
            assert_eq!(got, *sd_x);
        }
        let converged = rows
            .iter()
            .filter(|r| &r[col(&format!("{name}_converged"))] == "1")
            .count();
        assert_eq!(converged as u64, e.converged, "{name}");
    }
}
