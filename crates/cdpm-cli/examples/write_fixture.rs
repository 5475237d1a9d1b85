//! Writes a small MCAP file with every message type cdpm writes, with known values, for the
//! Python tests (`tests/python/test_rust_output.py`) to decode with the official `mcap_ros2`
//! decoder. Usage: `write_fixture OUTPUT.mcap`.
//!
//! Message `k` (k = 0..10) is logged at `T0 + k * 10 ms` and holds:
//! - `/joint_states` (sensor_msgs/msg/JointState): names `cable1_length`, `cable1_theta`,
//!   `cable2_length`, `cable2_phi`; positions `[1 + k, 0.1 * k, 2 + k, -0.1 * k]`; frame `base`.
//! - `/ground_truth` (geometry_msgs/msg/PoseStamped): position `(k, 2k, 3k)`, orientation
//!   `(0, 0, sin(k/20), cos(k/20))`, frame `world`.
//! - `/cdpm/pose` (geometry_msgs/msg/PoseWithCovarianceStamped): same pose, covariance
//!   `c[i] = i + k / 10`.
//! - `/cdpm/pose_foxglove` (foxglove.PoseInFrame, protobuf, from the Foxglove SDK):
//!   same pose.

use std::process::ExitCode;

use cdpm_cli::channels::{MessageChannels as _, WriteMessages as _};
use cdpm_cli::foxglove;
use cdpm_cli::mcap_io::{AtomicMcapWriter, WriteError};
use cdpm_cli::ros2::{
    Header, JointState, Point, Pose, PoseStamped, PoseWithCovariance, PoseWithCovarianceStamped,
    Quaternion, Time,
};

const T0: u64 = 1_700_000_000_000_000_000;

fn pose(k: f64) -> Pose {
    Pose {
        position: Point {
            x: k,
            y: 2.0 * k,
            z: 3.0 * k,
        },
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: (k / 20.0).sin(),
            w: (k / 20.0).cos(),
        },
    }
}

fn write(path: &str) -> Result<(), WriteError> {
    let mut w = AtomicMcapWriter::create(path)?;
    let joints = w.add_ros2_channel::<JointState>("/joint_states")?;
    let truth = w.add_ros2_channel::<PoseStamped>("/ground_truth")?;
    let est = w.add_ros2_channel::<PoseWithCovarianceStamped>("/cdpm/pose")?;
    let fox = w.add_foxglove_channel::<foxglove::PoseInFrame>("/cdpm/pose_foxglove")?;
    for i in 0..10u32 {
        let t = T0 + u64::from(i) * 10_000_000;
        let k = f64::from(i);
        let header = |frame: &str| Header {
            stamp: Time::from_nanos(t),
            frame_id: frame.into(),
        };
        let js = JointState {
            header: header("base"),
            name: [
                "cable1_length",
                "cable1_theta",
                "cable2_length",
                "cable2_phi",
            ]
            .map(String::from)
            .to_vec(),
            position: vec![1.0 + k, 0.1 * k, 2.0 + k, -0.1 * k],
            velocity: vec![],
            effort: vec![],
        };
        w.write_ros2(joints, t, &js)?;
        let ps = PoseStamped {
            header: header("world"),
            pose: pose(k),
        };
        w.write_ros2(truth, t, &ps)?;
        let mut covariance = [0.0; 36];
        for (j, c) in covariance.iter_mut().enumerate() {
            *c = j as f64 + k / 10.0;
        }
        let pwc = PoseWithCovarianceStamped {
            header: header("world"),
            pose: PoseWithCovariance {
                pose: pose(k),
                covariance,
            },
        };
        w.write_ros2(est, t, &pwc)?;
        let p = pose(k);
        let (q, o) = (p.position, p.orientation);
        let pif = foxglove::PoseInFrame {
            timestamp: Some(foxglove::timestamp(t)),
            frame_id: "world".into(),
            pose: Some(foxglove::pose([q.x, q.y, q.z], [o.x, o.y, o.z, o.w])),
        };
        w.write_foxglove(fox, t, &pif)?;
    }
    w.finish()?;
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let [_, path] = args.as_slice() else {
        eprintln!("usage: write_fixture OUTPUT.mcap");
        return ExitCode::from(2);
    };
    match write(path) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("write_fixture: {e}");
            ExitCode::from(1)
        }
    }
}
