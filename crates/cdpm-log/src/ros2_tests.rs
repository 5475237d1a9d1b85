use super::*;

fn round_trip<T: Ros2Message + PartialEq + fmt::Debug>(msg: &T) {
    let bytes = encode(msg).expect("encodes");
    // CDR little endian encapsulation header.
    assert_eq!(&bytes[..4], &[0, 1, 0, 0], "{}", T::TYPE_NAME);
    let back: T = decode(&bytes).expect("decodes");
    assert_eq!(&back, msg, "{}", T::TYPE_NAME);
    // Every strict prefix fails cleanly (no panic, no huge allocation).
    for cut in 0..bytes.len() {
        if let Ok(v) = decode::<T>(&bytes[..cut]) {
            // A prefix can only decode if the rest was padding.
            assert_eq!(&v, msg, "{} cut at {cut}", T::TYPE_NAME);
        }
    }
}

fn header() -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        },
        frame_id: "world".into(),
    }
}

fn pose() -> Pose {
    Pose {
        position: Point {
            x: 0.5,
            y: -1.25,
            z: 2.0,
        },
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.38268343236508984,
            w: 0.9238795325112867,
        },
    }
}

#[test]
fn every_type_round_trips() {
    round_trip(&Time {
        sec: -3,
        nanosec: 7,
    });
    round_trip(&header());
    round_trip(&Header::default());
    round_trip(&JointState {
        header: header(),
        name: vec!["cable1_length".into(), "cable1_theta".into(), "é".into()],
        position: vec![1.0, 0.1, -0.2],
        velocity: vec![],
        effort: vec![0.0; 3],
    });
    round_trip(&JointState::default());
    round_trip(&Point {
        x: 1.0,
        y: 2.0,
        z: 3.0,
    });
    round_trip(&Quaternion::default());
    round_trip(&pose());
    round_trip(&PoseStamped {
        header: header(),
        pose: pose(),
    });
    let mut covariance = [0.0; 36];
    for (i, c) in covariance.iter_mut().enumerate() {
        *c = i as f64 * 0.5;
    }
    let pwc = PoseWithCovariance {
        pose: pose(),
        covariance,
    };
    round_trip(&pwc);
    round_trip(&PoseWithCovarianceStamped {
        header: header(),
        pose: pwc,
    });
}

#[test]
fn layout_matches_ros2_cdr() {
    // Header{stamp: 1 s 2 ns, frame_id "a"}: sec, nanosec, then the string length including
    // the NUL terminator, the bytes and the NUL.
    let bytes = encode(&Header {
        stamp: Time { sec: 1, nanosec: 2 },
        frame_id: "a".into(),
    })
    .unwrap();
    assert_eq!(
        bytes,
        [0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 0, b'a', 0]
    );
    // float64 are aligned to 8 bytes counted from after the encapsulation header.
    let bytes = encode(&JointState {
        header: Header {
            stamp: Time::default(),
            frame_id: String::new(),
        },
        name: vec![],
        position: vec![1.0],
        velocity: vec![],
        effort: vec![],
    })
    .unwrap();
    // stamp 8, frame_id len 4 + NUL 1 -> 13, pad to 16, name len 4 -> 20, position len 4 -> 24,
    // the double at 24..32, velocity and effort lengths.
    assert_eq!(bytes.len() - 4, 40);
    assert_eq!(&bytes[4 + 24..4 + 32], &1.0f64.to_le_bytes());
    // The covariance is a fixed array: no length prefix.
    let n = encode(&PoseWithCovariance::default()).unwrap().len();
    assert_eq!(n, 4 + 7 * 8 + 36 * 8);
}

#[test]
fn big_endian_input_decodes() {
    // CDR_BE header, Time{sec: 1, nanosec: 2}.
    let bytes = [0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2];
    assert_eq!(decode::<Time>(&bytes).unwrap(), Time { sec: 1, nanosec: 2 });
}

#[test]
fn garbage_fails_with_a_typed_error() {
    // A huge string length must not be trusted.
    let mut bytes = vec![0, 1, 0, 0];
    bytes.extend_from_slice(&[0; 8]);
    bytes.extend_from_slice(&u32::MAX.to_le_bytes());
    bytes.extend_from_slice(b"abc");
    let err = decode::<Header>(&bytes).unwrap_err();
    assert!(matches!(
        err,
        CdrError::Decode {
            type_name: "std_msgs/msg/Header",
            ..
        }
    ));
    assert!(err.to_string().contains("std_msgs/msg/Header"), "{err}");
    // Huge sequence length.
    let mut bytes = encode(&JointState::default()).unwrap();
    bytes[4 + 16..4 + 20].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(decode::<JointState>(&bytes).is_err());
    // Not UTF-8.
    let mut bytes = encode(&header()).unwrap();
    bytes[4 + 12] = 0xff;
    assert!(decode::<Header>(&bytes).is_err());
    assert!(decode::<Time>(&[]).is_err());
    assert!(decode::<Time>(&[7, 7, 7, 7, 0, 0, 0, 0, 0, 0, 0, 0]).is_err());
}

#[test]
fn schema_text_has_rosbag2_layout() {
    let sep = "=".repeat(80);
    assert_eq!(
        schema_text::<PoseStamped>(),
        format!(
            "std_msgs/Header header\nPose pose\n\
             \n{sep}\nMSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n\
             \n{sep}\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n\
             \n{sep}\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n\
             \n{sep}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
             \n{sep}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
        )
    );
    // Each dependency appears once, even when reached twice.
    let text = schema_text::<PoseWithCovarianceStamped>();
    assert_eq!(text.matches("MSG: geometry_msgs/Pose\n").count(), 1);
    assert_eq!(text.matches("MSG: ").count(), 6);
    assert_eq!(schema_text::<Point>(), Point::DEFINITION);
    assert_eq!(
        schema_text_for("sensor_msgs/msg/JointState"),
        Some(schema_text::<JointState>())
    );
    assert_eq!(schema_text_for("nope/msg/Nope"), None);
}

#[test]
fn type_names() {
    assert!(is_type::<JointState>("sensor_msgs/msg/JointState"));
    assert!(is_type::<JointState>("sensor_msgs/JointState"));
    assert!(!is_type::<JointState>("sensor_msgs/msg/Joy"));
    assert_eq!(
        Time::from_nanos(1_500_000_000).to_nanos(),
        Some(1_500_000_000)
    );
    assert_eq!(
        Time {
            sec: -1,
            nanosec: 0
        }
        .to_nanos(),
        None
    );
}

#[test]
fn imu_round_trips_and_matches_a_hand_built_cdr_message() {
    let mut imu = Imu {
        header: Header {
            stamp: Time { sec: 3, nanosec: 4 },
            frame_id: "imu_link".into(),
        },
        orientation: Quaternion {
            x: 0.1,
            y: 0.2,
            z: 0.3,
            w: 0.9,
        },
        angular_velocity: Vector3 {
            x: 1.0,
            y: 2.0,
            z: 3.0,
        },
        linear_acceleration: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 9.81,
        },
        ..Imu::default()
    };
    imu.orientation_covariance[0] = -1.0;
    imu.linear_acceleration_covariance[8] = 0.5;
    round_trip(&imu);
    // ROS 2 CDR, little endian: sec, nanosec, frame_id (length with the NUL, bytes, NUL),
    // padding to 8 (counted after the encapsulation header: 21 → 24), then 4 + 9 + 3 + 9 + 3 + 9
    // float64 with no length prefixes (fixed arrays).
    let mut want = vec![0u8, 1, 0, 0];
    want.extend(3u32.to_le_bytes());
    want.extend(4u32.to_le_bytes());
    want.extend(9u32.to_le_bytes());
    want.extend(b"imu_link\0");
    want.extend([0; 3]);
    let mut doubles = vec![0.1, 0.2, 0.3, 0.9];
    doubles.extend(imu.orientation_covariance);
    doubles.extend([1.0, 2.0, 3.0]);
    doubles.extend([0.0; 9]);
    doubles.extend([0.0, 0.0, 9.81]);
    doubles.extend(imu.linear_acceleration_covariance);
    for d in doubles {
        want.extend(d.to_le_bytes());
    }
    assert_eq!(encode(&imu).unwrap(), want);
    let text = schema_text::<Imu>();
    assert!(text.starts_with("std_msgs/Header header\n"), "{text}");
    for dep in [
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
        "std_msgs/Header",
    ] {
        assert_eq!(text.matches(&format!("MSG: {dep}\n")).count(), 1, "{text}");
    }
    assert!(is_type::<Imu>("sensor_msgs/msg/Imu"));
}
