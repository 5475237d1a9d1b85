//! The robot-file format is documented by the TOML example at the top of
//! `src/robot_file.rs`. These tests read that example out of the source and parse it, and
//! parse it again with each optional key it shows commented out switched on, so that the
//! documentation cannot drift from the format.

use cdpm_analysis::RobotDescription;

const SOURCE: &str = include_str!("../src/robot_file.rs");

/// The ```toml blocks of the module documentation (`//!` lines).
fn toml_blocks() -> Vec<String> {
    let mut blocks = Vec::new();
    let mut current: Option<String> = None;
    for line in SOURCE.lines().filter_map(|l| l.strip_prefix("//!")) {
        let text = line.strip_prefix(' ').unwrap_or(line);
        match (&mut current, text.trim()) {
            (None, "```toml") => current = Some(String::new()),
            (Some(_), "```") => blocks.push(current.take().unwrap()),
            (Some(block), _) => {
                block.push_str(text);
                block.push('\n');
            }
            (None, _) => {}
        }
    }
    assert!(current.is_none(), "unterminated ```toml block");
    blocks
}

/// The lines of `block` that show an optional key commented out (`# key = value`), with
/// their index, and the line switched on.
fn commented_keys(block: &str) -> Vec<(usize, String)> {
    block
        .lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let rest = l.trim_start().strip_prefix("# ")?;
            let (key, _) = rest.split_once(" = ")?;
            key.chars()
                .all(|c| c.is_ascii_lowercase() || c == '_')
                .then(|| (i, rest.to_string()))
        })
        .collect()
}

#[test]
fn the_documented_example_parses() {
    let blocks = toml_blocks();
    assert_eq!(blocks.len(), 1, "one example in the format's documentation");
    let d = RobotDescription::from_toml_str(&blocks[0], "robot_file.rs documentation")
        .unwrap_or_else(|e| panic!("the documented example does not parse: {e}"));
    assert_eq!(d.name.as_deref(), Some("paper planar robot"));
    assert_eq!(d.cables.len(), 2);
    assert_eq!(d.cables[1].anchor, vec![1.0, 0.0]);
    assert_eq!(d.log.joint_states, vec!["/joint_states".to_string()]);
    assert_eq!(d.log.ground_truth, "/ground_truth");
    // A robot can be built from it.
    cdpm_analysis::DynRobot::new(d).unwrap();
}

#[test]
fn every_optional_key_shown_is_a_key_of_the_format() {
    let block = &toml_blocks()[0];
    let keys = commented_keys(block);
    assert!(keys.len() >= 10, "{keys:?}");
    for (i, line) in keys {
        let text: String = block
            .lines()
            .enumerate()
            .map(|(j, l)| if j == i { line.as_str() } else { l })
            .collect::<Vec<_>>()
            .join("\n");
        // Deserialisation only: some keys belong to other models than the example's
        // (`attachment` to rigid bodies, `theta_offset` to spatial robots), which the
        // validation of `from_toml_str` rejects with a message naming them.
        if let Err(e) = toml::from_str::<RobotDescription>(&text) {
            panic!("documented key `{line}` does not parse: {e}");
        }
    }
}

/// A 4-cable robot file with swivel pulleys and an AHRS builds the core robot it
/// describes, and bad platform sections are refused with the field named.
#[test]
fn pulleys_and_platform_sensors_in_a_robot_file() {
    let cable = |a: [f64; 3], r: [f64; 3]| {
        format!(
            "[[cable]]\nanchor = {a:?}\nattachment = {r:?}\nsensors = [\"length\", \"theta\"]\npulley_radius = 0.03\n"
        )
    };
    let (x, y, h, a) = (1.05, 1.15, 1.8, 0.075);
    let mut text = String::from(
        "model = \"spatial_rigid\"\nattitude = { sigma = [0.01, 0.01, 0.02], mount = [0.0, 0.0, 1.5707963267948966] }\n",
    );
    for (an, at) in [
        ([-x, -y, h], [-a, -a, 0.0]),
        ([x, -y, h], [a, -a, 0.0]),
        ([x, y, h], [a, a, 0.0]),
        ([-x, y, h], [-a, a, 0.0]),
    ] {
        text.push_str(&cable(an, at));
    }
    let d = RobotDescription::from_toml_str(&text, "four.toml").unwrap();
    assert_eq!(d.cables[2].pulley_radius, Some(0.03));
    let robot = cdpm_analysis::DynRobot::new(d.clone()).unwrap();
    // The pulley changes the lengths: the robot file's radius reached the core.
    let no_pulleys = {
        let mut d = d.clone();
        for c in &mut d.cables {
            c.pulley_radius = None;
        }
        cdpm_analysis::DynRobot::new(d).unwrap()
    };
    let pose = [0.1, 0.2, 0.8, 0.0, 0.0, 0.0];
    let (z, z0) = (
        robot.measure(&pose).unwrap(),
        no_pulleys.measure(&pose).unwrap(),
    );
    assert!((z[0] - z0[0]).abs() > 1e-4, "{} vs {}", z[0], z0[0]);
    // Where each straight part starts: on the pulley's circle, tangent to it, and the arc
    // from the anchor to there plus the straight part is the measured length.
    let st = robot.structure(&pose).unwrap();
    let frames = robot.anchor_frames();
    let p = nalgebra::Vector3::new(pose[0], pose[1], pose[2]);
    for (i, c) in d.cables.iter().enumerate() {
        let a = nalgebra::Vector3::from_column_slice(&c.anchor);
        let b = p + st.lever_arms[i];
        let v = frames[i].transpose() * (b - a);
        let e = nalgebra::Vector3::new(0.0, v.y, v.z).normalize();
        let centre = a + frames[i] * (e * 0.03);
        let exit = st.exits[i];
        assert!(((exit - centre).norm() - 0.03).abs() < 1e-12, "cable {i}");
        assert!((b - exit).dot(&(exit - centre)).abs() < 1e-12, "cable {i}");
        let arc = 0.03 * ((a - centre).dot(&(exit - centre)) / 0.03_f64.powi(2)).acos();
        assert!(
            (arc + (b - exit).norm() - z[3 * i]).abs() < 1e-12,
            "cable {i}"
        );
    }
    // Without pulleys the straight part starts at the anchor.
    let st0 = no_pulleys.structure(&pose).unwrap();
    for (c, exit) in d.cables.iter().zip(&st0.exits) {
        assert_eq!(exit.as_slice(), &c.anchor[..]);
    }
    // Round trip through TOML keeps the sensors.
    let back = RobotDescription::from_toml_str(&d.to_toml_string(), "again").unwrap();
    assert_eq!(back, d);
    for (bad, field) in [
        ("attitude = { sigma = [0.01, 0.01] }\n", "attitude"),
        ("tilt = { sigma = -1.0 }\n", "tilt"),
        ("attitude = { mount = [0.0, nan, 0.0] }\n", "attitude"),
    ] {
        let t = format!(
            "model = \"spatial_rigid\"\n{bad}{}",
            &text[text.find("[[cable]]").unwrap()..]
        );
        let e = RobotDescription::from_toml_str(&t, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{e}");
    }
    let t = text.replace("pulley_radius = 0.03", "pulley_radius = -0.03");
    let e = RobotDescription::from_toml_str(&t, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("pulley_radius"), "{e}");
    let planar = "model = \"planar_point\"\ntilt = { sigma = 0.01 }\n[[cable]]\nanchor = [0.0, 0.0]\n[[cable]]\nanchor = [1.0, 0.0]\n";
    let e = RobotDescription::from_toml_str(planar, "planar.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("tilt") && e.contains("spatial_rigid"), "{e}");
}

/// The robot files of docs/real-robots.md parse and build.
#[test]
fn the_real_robots_page_examples_parse() {
    const PAGE: &str = include_str!("../../../docs/real-robots.md");
    let mut found = 0;
    for block in PAGE.split("```toml\n").skip(1) {
        let text = block.split("```").next().unwrap_or_default();
        let d = RobotDescription::from_toml_str(text, "docs/real-robots.md")
            .unwrap_or_else(|e| panic!("a docs/real-robots.md example does not parse: {e}"));
        assert_eq!(d.imu_topic(), Some("/imu/data"));
        cdpm_analysis::DynRobot::new(d).unwrap();
        found += 1;
    }
    assert!(found >= 1);
}
