//! The binary never loses a user's data and never passes a failure off as a result: outputs
//! that are inputs or cannot be written are refused before any work, failed runs write
//! nothing, a robot file that does not match the log is an error or a plain warning, and
//! logs whose measurements are on other topics are found by schema.

mod common;

use std::path::Path;

use common::{cdpm, code, listing, partials, s, simulate, stderr, text};

const PLANAR: &str = "builtin:paper_planar";
const COGIRO: &str = "builtin:cogiro";

fn fuse(input: &Path, robot: &str, output: &Path, extra: &[&str]) -> std::process::Output {
    cdpm(
        &[
            &["fuse", s(input), "--robot", robot, "-o", s(output)],
            extra,
        ]
        .concat(),
    )
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn an_output_that_is_an_input_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = simulate(d, "sim.mcap", PLANAR, &["--samples", "300"]);
    let before = std::fs::read(&sim).unwrap();
    std::fs::hard_link(&sim, d.join("hard.mcap")).unwrap();
    std::os::unix::fs::symlink(&sim, d.join("soft.mcap")).unwrap();
    let dotted = d.join(".").join("sim.mcap");
    let outputs = [
        sim.clone(),
        dotted,
        d.join("hard.mcap"),
        d.join("soft.mcap"),
    ];
    for out in &outputs {
        for extra in [&[][..], &["--no-copy"][..]] {
            let o = fuse(&sim, PLANAR, out, extra);
            code(&o, 2);
            assert!(
                stderr(&o).contains("same file as the input"),
                "{}",
                text(&o)
            );
            assert!(o.stdout.is_empty(), "no work was done: {}", text(&o));
        }
    }
    // The robot file, and the report path, are inputs too.
    let robot = d.join("robot.toml");
    std::fs::write(&robot, cdpm_cli::robot::PAPER_PLANAR_TOML).unwrap();
    let robot_text = std::fs::read(&robot).unwrap();
    let fine = d.join("out.mcap");
    for (args, what) in [
        (vec!["--robot-as-output"], "--robot file"),
        (vec!["--report", s(&sim)], "the input"),
        (vec!["--report", s(&fine)], "the output"),
    ] {
        let o = if args[0] == "--robot-as-output" {
            fuse(&sim, s(&robot), &robot, &[])
        } else {
            fuse(&sim, s(&robot), &fine, &args)
        };
        code(&o, 2);
        assert!(stderr(&o).contains(what), "{}", text(&o));
    }
    // calibrate: the calibrated file over the --robot file, or over the log.
    for out in [&robot, &sim] {
        let o = cdpm(&["calibrate", s(&sim), "--robot", s(&robot), "-o", s(out)]);
        code(&o, 2);
        assert!(stderr(&o).contains("same file as the"), "{}", text(&o));
    }
    // simulate over its --robot file.
    let o = cdpm(&["simulate", "--robot", s(&robot), "-o", s(&robot)]);
    code(&o, 2);
    // regions writing regions.json over its robot file.
    let rdir = d.join("regions");
    std::fs::create_dir(&rdir).unwrap();
    let rrobot = rdir.join("regions.json");
    std::fs::copy(&robot, &rrobot).unwrap();
    let o = cdpm(&["regions", "--robot", s(&rrobot), "--out", s(&rdir)]);
    code(&o, 2);
    assert_eq!(
        std::fs::read(&sim).unwrap(),
        before,
        "the input is untouched"
    );
    assert_eq!(std::fs::read(&robot).unwrap(), robot_text);
    assert_eq!(std::fs::read(&rrobot).unwrap(), robot_text);
    assert!(!fine.exists());
    assert!(partials(d).is_empty());
}

#[test]
fn output_paths_are_checked_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = simulate(d, "sim.mcap", PLANAR, &["--samples", "300"]);
    for (out, what) in [
        (d.to_path_buf(), "is a directory"),
        (d.join("sub/"), "is a directory"),
        (d.join("missing/out.mcap"), "does not exist"),
        (sim.join("out.mcap"), "is not a folder"),
        (Path::new("/dev/null").to_path_buf(), "not a regular file"),
    ] {
        let o = fuse(&sim, PLANAR, &out, &[]);
        code(&o, 2);
        assert!(stderr(&o).contains(what), "{}: {}", out.display(), text(&o));
        let o = cdpm(&["calibrate", s(&sim), "--robot", PLANAR, "-o", s(&out)]);
        code(&o, 2);
        let o = cdpm(&["simulate", "--robot", PLANAR, "-o", s(&out)]);
        code(&o, 2);
    }
    assert_eq!(listing(d), ["sim.mcap"]);
}

#[test]
fn a_folder_that_cannot_be_written_is_refused_first() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(dir.path(), "sim.mcap", PLANAR, &["--samples", "300"]);
    let ro = dir.path().join("ro");
    // As root permissions do not stop a write, so the folder is a read-only mount.
    let _mount = match common::Mount::tmpfs(&ro, "1m", ",ro") {
        Ok(m) => m,
        Err(why) => {
            println!("skipped: no read-only folder to test with: {why}");
            return;
        }
    };
    let o = fuse(&sim, PLANAR, &ro.join("out.mcap"), &[]);
    code(&o, 2);
    assert!(
        stderr(&o).contains("cannot create files in"),
        "{}",
        text(&o)
    );
    assert!(o.stdout.is_empty());
}

#[test]
fn failed_runs_write_nothing_and_keep_a_previous_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = simulate(d, "sim.mcap", PLANAR, &["--samples", "300"]);
    let out = d.join("out.mcap");
    std::fs::write(&out, b"previous output").unwrap();
    // No JointState on the topic asked for: the error lists what the log holds.
    let o = fuse(&sim, PLANAR, &out, &["--topic", "/nothing_here"]);
    code(&o, 1);
    let e = stderr(&o);
    assert!(e.contains("no cable measurement found"), "{e}");
    assert!(
        e.contains("/joint_states (sensor_msgs/msg/JointState, cdr): 300 messages"),
        "{e}"
    );
    assert!(
        e.contains("/ground_truth (geometry_msgs/msg/PoseStamped, cdr): 300 messages"),
        "{e}"
    );
    // Joints named otherwise than the robot file says.
    let o = fuse(
        &sim,
        PLANAR,
        &out,
        &[
            "--length-joint",
            "rope<i>_len",
            "--phi-joint",
            "rope<i>_phi",
        ],
    );
    code(&o, 1);
    assert!(
        stderr(&o).contains("none of the robot file's joints (rope1_len"),
        "{}",
        text(&o)
    );
    // Not an MCAP file.
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"this is not an MCAP file at all").unwrap();
    let o = fuse(&junk, PLANAR, &out, &[]);
    code(&o, 1);
    assert_eq!(std::fs::read(&out).unwrap(), b"previous output");
    assert_eq!(listing(d), ["junk.mcap", "out.mcap", "sim.mcap"]);
    // The documented exception: a cut log's readable part is processed and written, and
    // stderr says so (exit 1).
    let big = simulate(d, "big.mcap", PLANAR, &["--samples", "12000"]);
    let bytes = std::fs::read(&big).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 4]).unwrap();
    let o = fuse(&cut, PLANAR, &out, &["--estimators", "lengths"]);
    code(&o, 1);
    assert!(stderr(&o).contains("the output holds the"), "{}", text(&o));
    assert!(std::fs::read(&out).unwrap().starts_with(b"\x89MCAP0\r\n"));
}

#[test]
fn a_robot_file_that_does_not_match_the_log_is_said_plainly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let planar = simulate(d, "planar.mcap", PLANAR, &["--samples", "200"]);
    let cogiro = simulate(d, "cogiro.mcap", COGIRO, &["--samples", "200"]);
    // Planar log, CoGiRo robot: nothing can be solved; exit 1 with the reason.
    let out = d.join("out.mcap");
    let o = fuse(&planar, COGIRO, &out, &[]);
    code(&o, 1);
    let e = stderr(&o);
    assert!(
        e.contains("no estimator solved any of the 200 samples"),
        "{e}"
    );
    assert!(
        e.contains("the robot file has 8 cables but the log has no measurement of cables 3–8"),
        "{e}"
    );
    assert!(!out.exists());
    // CoGiRo log, planar robot: solved, but plainly not this robot.
    let rep = d.join("report.json");
    let o = fuse(&cogiro, PLANAR, &out, &["--report", s(&rep), "--no-copy"]);
    code(&o, 0);
    let e = stderr(&o);
    assert!(
        e.contains("the robot file probably does not match the log"),
        "{e}"
    );
    assert!(e.contains("only 4 of the log's 24 joint names"), "{e}");
    assert!(e.contains("the log names joints of cables 1–8"), "{e}");
    let r = report(&rep);
    let mismatch = r["mismatch"].as_array().unwrap();
    assert!(mismatch.len() >= 2, "{mismatch:?}");
    let fusion = &r["estimators"][2];
    assert!(fusion["not_fitting"].as_u64().unwrap() > 150, "{fusion}");
    // --strict: an error, and nothing written.
    let strict_out = d.join("strict.mcap");
    let o = fuse(&cogiro, PLANAR, &strict_out, &["--strict"]);
    code(&o, 1);
    assert!(stderr(&o).contains("(--strict)"), "{}", text(&o));
    assert!(!strict_out.exists());
    // The right robot: no warning, and --strict passes.
    let o = fuse(
        &cogiro,
        COGIRO,
        &strict_out,
        &["--strict", "--report", s(&rep)],
    );
    code(&o, 0);
    assert!(!stderr(&o).contains("warning"), "{}", text(&o));
    assert!(report(&rep)["mismatch"].as_array().unwrap().is_empty());
}

#[test]
fn split_topic_and_json_logs_fuse_with_the_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, flag, topics) in [
        (
            "split.mcap",
            "--split-topics",
            vec!["/joint_states/angles", "/joint_states/lengths"],
        ),
        ("json.mcap", "--json", vec!["/cable_samples"]),
    ] {
        let sim = simulate(d, name, PLANAR, &["--samples", "300", flag]);
        let rep = d.join("r.json");
        let out = d.join("out.mcap");
        let o = fuse(&sim, PLANAR, &out, &["--report", s(&rep), "-q"]);
        code(&o, 0);
        assert!(stderr(&o).contains("found by their schema"), "{}", text(&o));
        let r = report(&rep);
        assert!(r["input_counts"]["samples"].as_u64().unwrap() >= 290, "{r}");
        let found: Vec<&str> = r["input_counts"]["discovered_topics"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_str().unwrap())
            .collect();
        let mut found = found;
        found.sort();
        assert_eq!(found, topics);
        // Without a summary (cut before it), the channels are found as they come.
        let bytes = std::fs::read(&sim).unwrap();
        let cut = d.join(format!("cut-{name}"));
        std::fs::write(&cut, &bytes[..bytes.len() * 9 / 10]).unwrap();
        let o = fuse(&cut, PLANAR, &out, &["--report", s(&rep), "-q"]);
        code(&o, 1);
        assert!(report(&rep)["input_counts"]["samples"].as_u64().unwrap() > 100);
    }
}

#[test]
fn a_measurement_that_does_not_fit_is_flagged_with_its_cable() {
    // A CoGiRo log whose cable 3 length encoder jumps by 0.3 m (30 σ) half-way: fusion
    // still converges there, and the report counts the flags on cable 3's length.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = simulate(d, "sim.mcap", COGIRO, &["--samples", "200"]);
    let jumped = d.join("jumped.mcap");
    common::jump_cable(&input, &jumped, 2, 0.3, 100);
    let rep = d.join("r.json");
    let out = d.join("out.mcap");
    let o = fuse(
        &jumped,
        COGIRO,
        &out,
        &["--estimators", "fusion", "--report", s(&rep)],
    );
    code(&o, 0);
    let r = report(&rep);
    let fusion = &r["estimators"][0];
    let flags = fusion["flags"].as_array().unwrap();
    let count = |f: &serde_json::Value| {
        ["length", "theta", "phi"]
            .iter()
            .map(|m| f[*m].as_u64().unwrap())
            .sum::<u64>()
    };
    // About one flag per jumped sample, none before the jump; least squares spreads the
    // jump over the other cables, so now and then another cable's length fits worst.
    let total: u64 = flags.iter().map(count).sum();
    assert!((90..=105).contains(&total), "{flags:?}");
    let c3 = flags.iter().find(|f| f["cable"] == 3).unwrap();
    assert_eq!(count(c3), c3["length"].as_u64().unwrap());
    for f in flags.iter().filter(|f| f["cable"] != 3) {
        assert!(3 * count(f) < count(c3), "{flags:?}");
    }
    assert!(fusion["converged"].as_u64().unwrap() >= 195, "{fusion}");
    assert!(
        stderr(&o).is_empty() || !stderr(&o).contains("error"),
        "{}",
        text(&o)
    );
}
