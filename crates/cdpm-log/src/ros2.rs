//! ROS 2 messages as rosbag2 records them: CDR-encoded (little endian, with the 4-byte
//! encapsulation header) on channels whose schema is the `ros2msg` text of the type.
//!
//! Only the types cdpm reads or writes are here: `sensor_msgs/msg/JointState` (cable lengths and
//! angles), `sensor_msgs/msg/Imu` (the platform's orientation), `geometry_msgs/msg/PoseStamped`
//! (ground truth, estimates) and `geometry_msgs/msg/PoseWithCovarianceStamped` (estimates with
//! their covariance).
//!
//! Decoding never trusts a length field in the data: strings are read element by element, so a
//! corrupt length fails with an "unexpected end" error instead of allocating gigabytes.

use serde::de::{self, DeserializeOwned, Deserializer, SeqAccess, Visitor};
use serde::ser::{SerializeTuple, Serializer};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::fmt;

/// The MCAP schema encoding of ROS 2 `.msg` definitions.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// The MCAP message encoding of ROS 2 messages.
pub const MESSAGE_ENCODING: &str = "cdr";

/// A message that failed to encode or decode.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// The bytes are not a valid CDR encoding of the type.
    #[error("cannot decode {type_name} from {len} bytes of CDR: {source}")]
    Decode {
        type_name: &'static str,
        len: usize,
        source: cdr::Error,
    },
    /// The message cannot be encoded (e.g. a sequence longer than 2³² elements).
    #[error("cannot encode {type_name} as CDR: {source}")]
    Encode {
        type_name: &'static str,
        source: cdr::Error,
    },
}

/// A ROS 2 message type cdpm knows how to encode and decode.
pub trait Ros2Message: Serialize + DeserializeOwned {
    /// The full type name, as rosbag2 writes it in the schema record: `pkg/msg/Type`.
    const TYPE_NAME: &'static str;
    /// The `.msg` definition of this type alone (no dependencies).
    const DEFINITION: &'static str;
    /// The types this definition refers to, as written in its fields (`pkg/Type`).
    const DEPENDENCIES: &'static [&'static str];
}

/// Encodes a message as CDR little endian, encapsulation header included.
pub fn encode<T: Ros2Message>(msg: &T) -> Result<Vec<u8>, CdrError> {
    cdr::serialize::<_, _, cdr::CdrLe>(msg, cdr::Infinite).map_err(|source| CdrError::Encode {
        type_name: T::TYPE_NAME,
        source,
    })
}

/// Decodes a CDR message (either endianness, as announced by its encapsulation header).
pub fn decode<T: Ros2Message>(bytes: &[u8]) -> Result<T, CdrError> {
    cdr::deserialize_from::<_, T, _>(bytes, cdr::Bounded(bytes.len() as u64)).map_err(|source| {
        CdrError::Decode {
            type_name: T::TYPE_NAME,
            len: bytes.len(),
            source,
        }
    })
}

/// The `ros2msg` schema text of `T`, laid out as rosbag2's `LocalMessageDefinitionSource`
/// does: the definition of `T`, then for every dependency (depth first, each once, in sorted
/// order) a line of 80 `=`, a line `MSG: pkg/Type` and that type's definition.
pub fn schema_text<T: Ros2Message>() -> String {
    let mut seen = BTreeSet::new();
    compose(T::DEFINITION, T::DEPENDENCIES, &mut seen)
}

/// The `ros2msg` schema text of a type given by name (`pkg/msg/Type` or `pkg/Type`), if cdpm
/// knows it.
pub fn schema_text_for(type_name: &str) -> Option<String> {
    let (definition, deps) = lookup(type_name)?;
    let mut seen = BTreeSet::new();
    Some(compose(definition, deps, &mut seen))
}

fn compose(definition: &str, deps: &[&'static str], seen: &mut BTreeSet<&'static str>) -> String {
    let mut text = definition.to_owned();
    let mut sorted: Vec<&'static str> = deps.to_vec();
    sorted.sort_unstable();
    for dep in sorted {
        if !seen.insert(dep) {
            continue;
        }
        let (dep_definition, dep_deps) =
            lookup(dep).expect("every dependency of a built-in type is built in");
        text.push('\n');
        text.push_str(&"=".repeat(80));
        text.push_str("\nMSG: ");
        text.push_str(dep);
        text.push('\n');
        text.push_str(&compose(dep_definition, dep_deps, seen));
    }
    text
}

/// Definition and dependencies of a built-in type, by `pkg/Type` or `pkg/msg/Type`.
fn lookup(type_name: &str) -> Option<(&'static str, &'static [&'static str])> {
    let short = type_name.replacen("/msg/", "/", 1);
    macro_rules! table {
        ($($t:ty),*) => {
            $(
                if short == <$t>::TYPE_NAME.replacen("/msg/", "/", 1) {
                    return Some((<$t>::DEFINITION, <$t>::DEPENDENCIES));
                }
            )*
        };
    }
    table!(
        Time,
        Header,
        JointState,
        Point,
        Quaternion,
        Vector3,
        Imu,
        Pose,
        PoseStamped,
        PoseWithCovariance,
        PoseWithCovarianceStamped,
        Twist,
        TwistWithCovariance,
        TwistWithCovarianceStamped
    );
    None
}

/// Whether a schema name denotes the given ROS 2 type (`pkg/msg/Type`, also accepting the
/// ROS 1 style `pkg/Type`).
pub fn is_type<T: Ros2Message>(schema_name: &str) -> bool {
    schema_name == T::TYPE_NAME || schema_name == T::TYPE_NAME.replacen("/msg/", "/", 1)
}

macro_rules! ros2_message {
    ($t:ty, $name:literal, [$($dep:literal),*], $def:expr) => {
        impl Ros2Message for $t {
            const TYPE_NAME: &'static str = $name;
            const DEFINITION: &'static str = $def;
            const DEPENDENCIES: &'static [&'static str] = &[$($dep),*];
        }
    };
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the epoch. Saturates outside the range of `sec: i32`.
    pub fn from_nanos(ns: u64) -> Self {
        let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        Self {
            sec,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch; `None` before it.
    pub fn to_nanos(self) -> Option<u64> {
        u64::try_from(self.sec)
            .ok()
            .map(|s| s * 1_000_000_000 + u64::from(self.nanosec))
    }
}
ros2_message!(
    Time,
    "builtin_interfaces/msg/Time",
    [],
    "int32 sec\nuint32 nanosec\n"
);

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    #[serde(deserialize_with = "cdr_string")]
    pub frame_id: String,
}
impl Header {
    /// The message's time: its stamp, or `log_time` when the stamp is zero or before the
    /// epoch (publishers that leave it unset).
    pub fn time_or(&self, log_time: u64) -> u64 {
        self.stamp.to_nanos().filter(|&t| t > 0).unwrap_or(log_time)
    }
}

ros2_message!(
    Header,
    "std_msgs/msg/Header",
    ["builtin_interfaces/Time"],
    "builtin_interfaces/Time stamp\nstring frame_id\n"
);

/// `sensor_msgs/msg/JointState`. cdpm reads cable lengths and angles from `position`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    #[serde(deserialize_with = "cdr_strings")]
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
ros2_message!(
    JointState,
    "sensor_msgs/msg/JointState",
    ["std_msgs/Header"],
    "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
);

/// `geometry_msgs/msg/Point`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros2_message!(
    Point,
    "geometry_msgs/msg/Point",
    [],
    "float64 x\nfloat64 y\nfloat64 z\n"
);

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    /// The identity rotation, as the ROS 2 definition's defaults.
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}
ros2_message!(
    Quaternion,
    "geometry_msgs/msg/Quaternion",
    [],
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
);

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros2_message!(
    Vector3,
    "geometry_msgs/msg/Vector3",
    [],
    "float64 x\nfloat64 y\nfloat64 z\n"
);

/// `sensor_msgs/msg/Imu`. cdpm reads `orientation` (the sensor's frame in the fixed frame);
/// `orientation_covariance[0] == -1` marks a message without an orientation (ROS 2's
/// convention, also for the angular velocity and the linear acceleration).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    #[serde(with = "fixed_array")]
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    #[serde(with = "fixed_array")]
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    #[serde(with = "fixed_array")]
    pub linear_acceleration_covariance: [f64; 9],
}
ros2_message!(
    Imu,
    "sensor_msgs/msg/Imu",
    [
        "std_msgs/Header",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3"
    ],
    "std_msgs/Header header\n\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n"
);

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

impl Pose {
    /// The pose of a position and a quaternion `[x, y, z, w]`.
    pub fn new(p: [f64; 3], q: [f64; 4]) -> Self {
        Pose {
            position: Point {
                x: p[0],
                y: p[1],
                z: p[2],
            },
            orientation: Quaternion {
                x: q[0],
                y: q[1],
                z: q[2],
                w: q[3],
            },
        }
    }
}
ros2_message!(
    Pose,
    "geometry_msgs/msg/Pose",
    ["geometry_msgs/Point", "geometry_msgs/Quaternion"],
    "Point position\nQuaternion orientation\n"
);

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}
ros2_message!(
    PoseStamped,
    "geometry_msgs/msg/PoseStamped",
    ["geometry_msgs/Pose", "std_msgs/Header"],
    "std_msgs/Header header\nPose pose\n"
);

/// `geometry_msgs/msg/PoseWithCovariance`: the row-major 6×6 covariance of
/// (x, y, z, rotation about X, about Y, about Z).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}
ros2_message!(
    PoseWithCovariance,
    "geometry_msgs/msg/PoseWithCovariance",
    ["geometry_msgs/Pose"],
    "Pose pose\nfloat64[36] covariance\n"
);

/// `geometry_msgs/msg/PoseWithCovarianceStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovarianceStamped {
    pub header: Header,
    pub pose: PoseWithCovariance,
}
ros2_message!(
    PoseWithCovarianceStamped,
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    ["geometry_msgs/PoseWithCovariance", "std_msgs/Header"],
    "std_msgs/Header header\nPoseWithCovariance pose\n"
);

/// `geometry_msgs/msg/Twist`: linear and angular velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}
ros2_message!(
    Twist,
    "geometry_msgs/msg/Twist",
    ["geometry_msgs/Vector3"],
    "Vector3 linear\nVector3 angular\n"
);

/// `geometry_msgs/msg/TwistWithCovariance`: the row-major 6×6 covariance of (linear x, y,
/// z, angular x, y, z).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}
ros2_message!(
    TwistWithCovariance,
    "geometry_msgs/msg/TwistWithCovariance",
    ["geometry_msgs/Twist"],
    "Twist twist\nfloat64[36] covariance\n"
);

/// `geometry_msgs/msg/TwistWithCovarianceStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovarianceStamped {
    pub header: Header,
    pub twist: TwistWithCovariance,
}
ros2_message!(
    TwistWithCovarianceStamped,
    "geometry_msgs/msg/TwistWithCovarianceStamped",
    ["geometry_msgs/TwistWithCovariance", "std_msgs/Header"],
    "std_msgs/Header header\nTwistWithCovariance twist\n"
);

/// A CDR string read as a sequence of bytes: the length is then only a bound of the loop,
/// never an allocation size, and a bad length fails at the end of the data.
fn cdr_string<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    CdrStr::deserialize(d).map(|s| s.0)
}

fn cdr_strings<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    Vec::<CdrStr>::deserialize(d).map(|v| v.into_iter().map(|s| s.0).collect())
}

struct CdrStr(String);

impl<'de> Deserialize<'de> for CdrStr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = CdrStr;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a NUL-terminated UTF-8 string")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<CdrStr, A::Error> {
                let mut bytes = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(256));
                while let Some(b) = seq.next_element::<u8>()? {
                    bytes.push(b);
                }
                if bytes.last() == Some(&0) {
                    bytes.pop();
                }
                String::from_utf8(bytes)
                    .map(CdrStr)
                    .map_err(|e| de::Error::custom(format!("string is not UTF-8: {e}")))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<CdrStr, E> {
                Ok(CdrStr(v.to_owned()))
            }
            fn visit_string<E: de::Error>(self, v: String) -> Result<CdrStr, E> {
                Ok(CdrStr(v))
            }
        }
        d.deserialize_seq(V)
    }
}

/// `float64[N]` (covariances) as a fixed-size CDR array: N doubles, no length prefix.
mod fixed_array {
    use super::*;

    pub fn serialize<S: Serializer, const N: usize>(v: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for x in v {
            t.serialize_element(x)?;
        }
        t.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        struct V<const N: usize>;
        impl<'de, const N: usize> Visitor<'de> for V<N> {
            type Value = [f64; N];
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "{N} float64 values")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; N], A::Error> {
                let mut out = [0.0; N];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                Ok(out)
            }
        }
        d.deserialize_tuple(N, V::<N>)
    }
}

#[cfg(test)]
#[path = "ros2_tests.rs"]
mod tests;
