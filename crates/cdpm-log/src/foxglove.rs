//! Foxglove messages through the Foxglove SDK: the SDK's message types
//! (`foxglove::messages`, e.g. `foxglove.PoseInFrame`), encoded as protobuf with the SDK's
//! schemas (a serialised `FileDescriptorSet`), exactly as the SDK's own MCAP writer records
//! them. cdpm's writer ([`crate::mcap_io`]) writes the bytes, so that an output is still
//! written completely or not at all.

pub use ::foxglove::Encode;
pub use ::foxglove::messages::{
    Color, FrameTransform, Point3, Pose, PoseInFrame, Quaternion, SceneUpdate, Timestamp, Vector3,
};

/// The MCAP message encoding of the SDK's types.
pub const MESSAGE_ENCODING: &str = "protobuf";

/// Foxglove's time `ns` nanoseconds after the epoch (saturating at `u32::MAX` seconds, the
/// type's range).
pub fn timestamp(ns: u64) -> Timestamp {
    let sec = (ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32;
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// The MCAP schema of `T`: (name, encoding, data).
pub fn schema<T: Encode>() -> (String, String, Vec<u8>) {
    // Every type of `foxglove::messages` has its schema; a type without one is a programming
    // error, caught by the tests of each channel cdpm writes.
    let s = T::get_schema().expect("a Foxglove message type has a schema");
    (s.name, s.encoding, s.data.into_owned())
}

/// Encodes `msg` into `buf` (cleared first).
pub fn encode<T: Encode>(msg: &T, buf: &mut Vec<u8>) -> Result<(), T::Error> {
    buf.clear();
    msg.encode(buf)
}

/// A `foxglove.Pose` from a position and a unit quaternion `[x, y, z, w]`.
pub fn pose(position: [f64; 3], orientation: [f64; 4]) -> Pose {
    let [x, y, z] = position;
    let [qx, qy, qz, qw] = orientation;
    Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::foxglove::Decode;

    #[test]
    fn pose_in_frame_round_trips_through_the_sdk() {
        let msg = PoseInFrame {
            timestamp: Some(timestamp(1_700_000_000_250_000_000)),
            frame_id: "world".into(),
            pose: Some(pose([1.0, 2.0, 3.0], [0.0, 0.0, 0.6, 0.8])),
        };
        let mut buf = vec![1, 2, 3];
        encode(&msg, &mut buf).unwrap();
        let back = PoseInFrame::decode(&buf[..]).unwrap();
        assert_eq!(back, msg);
        let ts = back.timestamp.unwrap();
        assert_eq!((ts.sec(), ts.nsec()), (1_700_000_000, 250_000_000));
        let (name, encoding, data) = schema::<PoseInFrame>();
        assert_eq!(
            (name.as_str(), encoding.as_str()),
            ("foxglove.PoseInFrame", "protobuf")
        );
        assert!(!data.is_empty());
    }

    #[test]
    fn timestamps_saturate() {
        let ts = timestamp(u64::MAX);
        assert_eq!(ts.sec(), u32::MAX);
        assert_eq!(ts.nsec(), (u64::MAX % 1_000_000_000) as u32);
    }
}
