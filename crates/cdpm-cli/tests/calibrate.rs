//! `cdpm simulate` (offsets) → `cdpm calibrate` → `cdpm fuse`, through the binary: the
//! calibrated robot file lowers the fusion error against ground truth.

use std::path::Path;
use std::process::{Command, Output};

fn cdpm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cdpm"))
        .args(args)
        .output()
        .expect("cdpm runs")
}

/// The robot every test simulates and calibrates.
const ROBOT: &str = "builtin:paper_planar";

/// `cdpm simulate --robot ROBOT -o DIR/sim.mcap EXTRA…`, which must succeed; the log's path.
fn simulate(dir: &Path, extra: &[&str]) -> String {
    let sim = dir.join("sim.mcap").to_str().unwrap().to_string();
    ok(&cdpm(
        &[&["simulate", "--robot", ROBOT, "-o", &sim], extra].concat(),
    ));
    sim
}

/// `cdpm calibrate INPUT --robot ROBOT -o OUTPUT EXTRA…`.
fn calibrate(input: &str, output: &str, extra: &[&str]) -> Output {
    cdpm(&[&["calibrate", input, "--robot", ROBOT, "-o", output], extra].concat())
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn fusion_rms(dir: &Path, sim: &str, robot: &str, name: &str) -> f64 {
    let out = dir.join(format!("{name}.mcap"));
    let rep = dir.join(format!("{name}.json"));
    let o = cdpm(&[
        "fuse",
        sim,
        "--robot",
        robot,
        "-o",
        out.to_str().unwrap(),
        "--estimators",
        "fusion",
        "--no-copy",
        "--report",
        rep.to_str().unwrap(),
        "-q",
    ]);
    ok(&o);
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rep).unwrap()).unwrap();
    r["estimators"][0]["errors"]["raw"]["rms_cm"]
        .as_f64()
        .unwrap()
}

#[test]
fn calibration_lowers_the_fusion_error() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(
        dir.path(),
        &[
            "--samples",
            "1500",
            "--seed",
            "5",
            "--length-offset",
            "0.02",
            "--angle-offset",
            "0.05",
        ],
    );
    let cal = dir.path().join("cal.toml");
    let cal_s = cal.to_str().unwrap();
    let o = calibrate(&sim, cal_s, &["--max-samples", "600", "--window", "0..14"]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("cable[0].length_offset"), "{stdout}");
    assert!(stdout.contains("cost:"), "{stdout}");
    assert!(stdout.contains("outliers down-weighted"), "{stdout}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("in the window, 600 used"), "{stderr}");
    let text = std::fs::read_to_string(&cal).unwrap();
    assert!(text.contains("length_offset"), "{text}");

    let nominal = fusion_rms(dir.path(), &sim, ROBOT, "nominal");
    let calibrated = fusion_rms(dir.path(), &sim, cal_s, "calibrated");
    eprintln!("fusion rms: nominal {nominal:.3} cm, calibrated {calibrated:.3} cm");
    assert!(
        calibrated < 0.6 * nominal,
        "nominal {nominal} cm, calibrated {calibrated} cm"
    );
}

#[test]
fn unobservable_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(dir.path(), &["--samples", "300"]);
    let cal = dir.path().join("cal.toml");
    let cal_s = cal.to_str().unwrap();
    // Anchors and a scale together: the scale is a gauge freedom, held and explained.
    let o = calibrate(&sim, cal_s, &["--anchors", "--scale"]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("fixed (held at nominal):"), "{stdout}");
    assert!(stdout.contains("length_scale:"), "{stdout}");
    // Usage errors: 2.
    let o = calibrate(&sim, cal_s, &["--no-offsets"]);
    assert_eq!(o.status.code(), Some(2));
    let o = calibrate(&sim, cal_s, &["--window", "5..1"]);
    assert_eq!(o.status.code(), Some(2));
    // Unreadable input: 1, nothing written.
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"not an mcap file").unwrap();
    let out2 = dir.path().join("cal2.toml");
    let o = calibrate(bad.to_str().unwrap(), out2.to_str().unwrap(), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!out2.exists());
}
