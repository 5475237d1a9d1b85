//! Malformed robot files are rejected with the file, the field and the line; geometry
//! that no estimator can use is an error at load time, geometry that only some estimators
//! cannot use is a warning that names them.

use cdpm_analysis::{DynRobot, RobotDescription};

/// An 8-cable spatial rigid-body robot: anchors at the corners of a 4 × 3 × 3 m box,
/// attachments at the corners of a 0.4 × 0.4 × 0.2 m platform. `cable(i)` returns the
/// lines of cable `i`, which a case may replace.
fn robot_text(top: &str, cable: impl Fn(usize, String) -> String, cables: usize) -> String {
    let mut s = format!("model = \"spatial_rigid\"\n{top}\n");
    for i in 0..cables {
        let k = i % 8;
        let (x, y, z) = (
            if k & 1 == 0 { -2.0 } else { 2.0 },
            if k & 2 == 0 { -1.5 } else { 1.5 },
            if k & 4 == 0 { 0.0 } else { 3.0 },
        );
        let attachment = format!("[{}, {}, {}]", x * 0.1, y * 0.4 / 3.0, z / 3.0 * 0.2 - 0.1);
        let body = format!("anchor = [{x}, {y}, {z}]\nattachment = {attachment}\n");
        s.push_str(&format!("\n[[cable]]\n{}", cable(i, body)));
    }
    s
}

fn plain(_: usize, body: String) -> String {
    body
}

/// The 1-based line of the first line of `text` equal to `line`.
fn line_of(text: &str, line: &str) -> usize {
    1 + text
        .lines()
        .position(|l| l == line)
        .unwrap_or_else(|| panic!("no line {line:?} in\n{text}"))
}

/// The `n`-th (0-based) `[[cable]]` header line.
fn cable_header(text: &str, n: usize) -> usize {
    1 + text
        .lines()
        .enumerate()
        .filter(|(_, l)| *l == "[[cable]]")
        .nth(n)
        .unwrap()
        .0
}

/// Load `text` from a file and return the error message, or panic if it loads.
fn load_error(text: &[u8]) -> (String, String) {
    let dir = std::env::temp_dir().join(format!("cdpm-robot-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("r{}.toml", text.len()));
    std::fs::write(&path, text).unwrap();
    let result = RobotDescription::from_toml_file(&path).and_then(|d| DynRobot::new(d).map(|_| ()));
    let _ = std::fs::remove_file(&path);
    match result {
        Ok(()) => panic!("accepted:\n{}", String::from_utf8_lossy(text)),
        Err(e) => (path.display().to_string(), e.to_string()),
    }
}

/// `text` is rejected with `path:line: field:` and a message containing `needle`.
fn assert_rejected(text: &str, line: usize, field: &str, needle: &str) {
    let (path, msg) = load_error(text.as_bytes());
    let want = format!("{path}:{line}: {field}: ");
    assert!(msg.starts_with(&want), "want {want:?}, got {msg:?}");
    assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
}

#[test]
fn well_posed_robot_loads_without_warnings() {
    let d = RobotDescription::from_toml_str(&robot_text("", plain, 8), "ok.toml").unwrap();
    assert!(DynRobot::new(d).unwrap().warnings().is_empty());
}

#[test]
fn top_level_values_out_of_range_name_their_line() {
    for (top, field, needle) in [
        ("sigma_length = 1e300", "sigma_length", "between"),
        ("sigma_angle = 1e-300", "sigma_angle", "between"),
        ("alpha_length = -1.0", "alpha_length", "> 0"),
        ("length_scale = 0.0", "length_scale", "> 0"),
        ("attitude = { sigma = 1e300 }", "attitude.sigma", "between"),
    ] {
        let text = robot_text(top, plain, 8);
        assert_rejected(&text, line_of(&text, top), field, needle);
    }
}

#[test]
fn cable_counts_name_a_cable_header() {
    let text = robot_text("", plain, 1);
    assert_rejected(&text, cable_header(&text, 0), "cable[0]", "1 cables");
    let text = robot_text("", plain, 17);
    assert_rejected(&text, cable_header(&text, 16), "cable[16]", "17 cables");
}

#[test]
fn bad_cable_values_name_their_line() {
    let frame = "frame = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]";
    let cases: [(usize, &str, &str, &str); 7] = [
        (2, frame, "cable[2].frame", "not a rotation"),
        (1, "t_min = nan", "cable[1].t_min", "finite"),
        (7, "t_min = 5.0\nt_max = 2.0", "cable[7].t_max", ">= t_min"),
        (3, "anchor = [1e308, 0.0, 3.0]", "cable[3].anchor", "metres"),
        (4, "sigma_theta = 1e300", "cable[4].sigma_theta", "between"),
        (5, "pulley_radius = -0.01", "cable[5].pulley_radius", ">= 0"),
        (
            6,
            "joint_length = \"cable1_length\"",
            "cable[6].joint_length",
            "cable[0]",
        ),
    ];
    for (k, line, field, needle) in cases {
        let text = robot_text(
            "",
            |i, body| {
                if i != k {
                    body
                } else if line.starts_with("anchor") {
                    format!("{line}\nattachment = [0.0, 0.0, 0.0]\n")
                } else {
                    format!("{body}{line}\n")
                }
            },
            8,
        );
        let last = line.lines().last().unwrap_or(line);
        assert_rejected(&text, line_of(&text, last), field, needle);
    }
}

#[test]
fn a_cable_given_twice_names_the_second_anchor() {
    let first = robot_text("", plain, 8);
    let anchor0 = first
        .lines()
        .find(|l| l.starts_with("anchor"))
        .unwrap()
        .to_string();
    let text = robot_text(
        "",
        |i, body| {
            if i == 1 {
                let mut lines = first.lines().skip_while(|l| *l != anchor0);
                format!("{}\n{}\n", lines.next().unwrap(), lines.next().unwrap())
            } else {
                body
            }
        },
        8,
    );
    let line = 1 + text
        .lines()
        .enumerate()
        .filter(|(_, l)| *l == anchor0)
        .nth(1)
        .unwrap()
        .0;
    assert_rejected(&text, line, "cable[1].anchor", "coincident anchors");
}

#[test]
fn non_utf8_bytes_give_line_and_column() {
    let mut text = robot_text("", plain, 8).into_bytes();
    let at = text.len() - 3;
    text[at] = 0xff;
    let (line, column) = {
        let before = &text[..at];
        let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
        let col = 1 + before.iter().rev().take_while(|&&b| b != b'\n').count();
        (line, col)
    };
    let (path, msg) = load_error(&text);
    assert_eq!(
        msg,
        format!("{path}: line {line}, column {column}: not UTF-8 text (byte 0xff)")
    );
}

#[test]
fn undeterminable_geometry_is_an_error_at_load_time() {
    // All attachments at one point and no attitude sensor: no sensor sees the rotation.
    let text = robot_text(
        "",
        |_, body| {
            let anchor = body.lines().next().unwrap().to_string();
            format!("{anchor}\nattachment = [0.0, 0.0, 0.0]\n")
        },
        8,
    );
    assert_rejected(&text, cable_header(&text, 0), "cable[0]", "no estimator");
    // The same platform with an attitude sensor is a robot.
    let with_ahrs = text.replace(
        "model = \"spatial_rigid\"\n",
        "model = \"spatial_rigid\"\nattitude = {}\n",
    );
    let d = RobotDescription::from_toml_str(&with_ahrs, "ahrs.toml").unwrap();
    DynRobot::new(d).unwrap();

    // All anchors at one point with lengths only.
    let text = robot_text(
        "",
        |_, body| {
            let attachment = body.lines().nth(1).unwrap().to_string();
            format!("anchor = [0.0, 0.0, 3.0]\n{attachment}\nsensors = [\"length\"]\n")
        },
        8,
    );
    assert_rejected(&text, cable_header(&text, 0), "cable[0]", "rank");
}

#[test]
fn geometry_degenerate_for_some_estimators_is_a_warning_naming_them() {
    // All anchors at one point, lengths and angles: each cable's vector is measured, so
    // fusion sees the pose; lengths alone do not.
    let text = robot_text(
        "",
        |_, body| {
            let attachment = body.lines().nth(1).unwrap().to_string();
            format!("anchor = [0.0, 0.0, 3.0]\n{attachment}\n")
        },
        8,
    );
    let d = RobotDescription::from_toml_str(&text, "one-anchor.toml").unwrap();
    let robot = DynRobot::new(d).unwrap();
    let w = robot.warnings();
    assert!(
        w.iter()
            .any(|w| w.starts_with("one-anchor.toml: lengths only cannot determine the pose")),
        "{w:?}"
    );
    assert!(!w.iter().any(|w| w.contains("fusion")), "{w:?}");
}

#[test]
fn an_imu_topic_needs_a_spatial_rigid_body_and_a_name() {
    let planar = "model = \"planar_point\"\n\n[[cable]]\nanchor = [0.0, 0.0]\n\n[[cable]]\nanchor = [1.0, 0.0]\n\n[log]\nimu = \"/imu\"\n";
    assert_rejected(planar, 10, "log.imu", "spatial_rigid");
    let empty = format!("{}\n[log]\nimu = \" \"\n", robot_text("", plain, 8));
    assert_rejected(
        &empty,
        line_of(&empty, "imu = \" \""),
        "log.imu",
        "must not be empty",
    );
    let ok = format!("{}\n[log]\nimu = \"/imu/data\"\n", robot_text("", plain, 8));
    let d = RobotDescription::from_toml_str(&ok, "ok.toml").unwrap();
    assert_eq!(d.imu_topic(), Some("/imu/data"));
}
