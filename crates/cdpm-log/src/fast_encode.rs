//! Hand-written encoders of `fuse`'s per-sample output messages into reused buffers: the
//! same bytes as the serde encoders ([`crate::ros2::encode`], `serde_json` of the
//! diagnostics), without the per-message allocations and serde
//! machinery. The tests check the bytes against the serde encoders.

/// `geometry_msgs/msg/PoseWithCovarianceStamped` as CDR little endian (encapsulation header
/// included), appended to `buf` (cleared first).
pub fn pose_with_covariance_stamped(
    buf: &mut Vec<u8>,
    stamp: crate::ros2::Time,
    frame_id: &str,
    position: [f64; 3],
    orientation: [f64; 4],
    covariance: &[f64; 36],
) {
    buf.clear();
    buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    buf.extend_from_slice(&stamp.sec.to_le_bytes());
    buf.extend_from_slice(&stamp.nanosec.to_le_bytes());
    buf.extend_from_slice(&(frame_id.len() as u32 + 1).to_le_bytes());
    buf.extend_from_slice(frame_id.as_bytes());
    buf.push(0);
    // Alignment is relative to the end of the encapsulation header.
    while !(buf.len() - 4).is_multiple_of(8) {
        buf.push(0);
    }
    for v in position.iter().chain(&orientation).chain(covariance) {
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// An unsigned integer in decimal, as `Display` writes it (without `core::fmt`, which costs
/// more than the digits at some ten integers per sample).
fn put_uint(buf: &mut Vec<u8>, mut v: u64) {
    let mut digits = [0u8; 20];
    let mut i = digits.len();
    loop {
        i -= 1;
        digits[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    buf.extend_from_slice(&digits[i..]);
}

/// A number as serde_json writes it (`null` when not finite).
fn json_f64(buf: &mut Vec<u8>, v: f64) {
    // Writing to a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *buf, &v);
}

/// A string as serde_json writes it (quoted, escaped).
pub fn json_string(buf: &mut Vec<u8>, s: &str) {
    let _ = serde_json::to_writer(&mut *buf, s);
}

/// One estimator's entry of the diagnostics message.
#[derive(Debug, Clone, Copy)]
pub struct DiagFields<'a> {
    pub converged: bool,
    pub iterations: u32,
    /// `None` is written as `null`.
    pub cost: Option<f64>,
    /// Left out when `None`.
    pub error: Option<&'a str>,
    /// Whether the cost is what the σ explain; left out when `None` (no estimate).
    pub fits: Option<bool>,
    /// The measurement that does not fit; left out when `None`.
    pub outlier: Option<Outlier<'a>>,
}

/// The measurement with the largest normalised residual, above the flag threshold.
#[derive(Debug, Clone, Copy)]
pub struct Outlier<'a> {
    /// Cable number, from 1.
    pub cable: usize,
    /// `length`, `theta` or `phi`.
    pub sensor: &'static str,
    pub residual: f64,
    /// Every normalised residual of the sample, `[length, θ, φ]` per cable (NaN: not in use).
    pub residuals: &'a [f64],
}

/// Starts the diagnostics message (`buf` cleared first).
pub fn diag_start(buf: &mut Vec<u8>, timestamp_ns: u64) {
    buf.clear();
    buf.extend_from_slice(b"{\"timestamp_ns\":");
    put_uint(buf, timestamp_ns);
}

/// Appends one estimator's entry (entries in name order, as serde writes a map).
pub fn diag_entry(buf: &mut Vec<u8>, name: &str, e: &DiagFields<'_>) {
    buf.push(b',');
    json_string(buf, name);
    buf.extend_from_slice(if e.converged {
        b":{\"converged\":true,\"iterations\":"
    } else {
        b":{\"converged\":false,\"iterations\":"
    });
    put_uint(buf, u64::from(e.iterations));
    buf.extend_from_slice(b",\"cost\":");
    match e.cost {
        Some(c) => json_f64(buf, c),
        None => buf.extend_from_slice(b"null"),
    }
    if let Some(err) = e.error {
        buf.extend_from_slice(b",\"error\":");
        json_string(buf, err);
    }
    if let Some(f) = e.fits {
        buf.extend_from_slice(if f {
            b",\"fits\":true"
        } else {
            b",\"fits\":false"
        });
    }
    if let Some(o) = &e.outlier {
        outlier(buf, o);
    }
    buf.push(b'}');
}

fn outlier(buf: &mut Vec<u8>, o: &Outlier<'_>) {
    buf.extend_from_slice(b",\"outlier\":{\"cable\":");
    put_uint(buf, o.cable as u64);
    buf.extend_from_slice(b",\"sensor\":");
    json_string(buf, o.sensor);
    buf.extend_from_slice(b",\"residual\":");
    json_f64(buf, o.residual);
    buf.extend_from_slice(b",\"residuals\":{");
    for (k, key) in ["length", "theta", "phi"].iter().enumerate() {
        if k > 0 {
            buf.push(b',');
        }
        json_string(buf, key);
        buf.extend_from_slice(b":[");
        for (i, v) in o.residuals.iter().skip(k).step_by(3).enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            // NaN: not in use, written as serde writes `None`.
            json_f64(buf, *v);
        }
        buf.push(b']');
    }
    buf.extend_from_slice(b"}}");
}

/// Ends the diagnostics message.
pub fn diag_end(buf: &mut Vec<u8>) {
    buf.push(b'}');
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use serde::Serialize;

    use super::*;
    use crate::ros2::{self, Header, Pose, PoseWithCovariance, PoseWithCovarianceStamped, Time};

    #[test]
    fn integers_as_display_writes_them() {
        let mut buf = Vec::new();
        for v in [
            0,
            1,
            9,
            10,
            99,
            100,
            4_294_967_295,
            1_700_000_000_000_000_001,
            u64::MAX,
        ] {
            buf.clear();
            put_uint(&mut buf, v);
            assert_eq!(String::from_utf8_lossy(&buf), v.to_string());
        }
    }

    #[test]
    fn cdr_matches_serde() {
        let mut buf = Vec::new();
        for frame in ["", "w", "world", "map_frame", "abcdefg", "ünï"] {
            for t in [0u64, 1_700_000_000_123_456_789, u64::MAX] {
                let stamp = Time::from_nanos(t);
                let p = [1.5, -2.25e-7, f64::NAN];
                let q = [0.1, 0.2, -0.3, 0.9];
                let mut cov = [0.0; 36];
                for (i, c) in cov.iter_mut().enumerate() {
                    *c = i as f64 * 1.1e-5 - 3.0;
                }
                cov[7] = f64::INFINITY;
                let msg = PoseWithCovarianceStamped {
                    header: Header {
                        stamp,
                        frame_id: frame.into(),
                    },
                    pose: PoseWithCovariance {
                        pose: Pose::new(p, q),
                        covariance: cov,
                    },
                };
                pose_with_covariance_stamped(&mut buf, stamp, frame, p, q, &cov);
                assert_eq!(buf, ros2::encode(&msg).unwrap(), "frame {frame:?}");
            }
        }
    }

    #[test]
    fn diagnostics_match_serde() {
        // The serde version `fuse` used.
        #[derive(Serialize)]
        struct Residuals {
            length: Vec<Option<f64>>,
            theta: Vec<Option<f64>>,
            phi: Vec<Option<f64>>,
        }
        #[derive(Serialize)]
        struct OutlierEntry {
            cable: usize,
            sensor: &'static str,
            residual: f64,
            residuals: Residuals,
        }
        #[derive(Serialize)]
        struct DiagEntry {
            converged: bool,
            iterations: u32,
            cost: Option<f64>,
            #[serde(skip_serializing_if = "Option::is_none")]
            error: Option<String>,
            #[serde(skip_serializing_if = "Option::is_none")]
            fits: Option<bool>,
            #[serde(skip_serializing_if = "Option::is_none")]
            outlier: Option<OutlierEntry>,
        }
        let residuals = [0.5, f64::NAN, -0.25, 12.75, f64::NAN, 1e-17];
        let some = |v: &[f64], k: usize| -> Vec<Option<f64>> {
            v.iter()
                .skip(k)
                .step_by(3)
                .map(|x| x.is_finite().then_some(*x))
                .collect()
        };
        #[derive(Serialize)]
        struct Diag<'a> {
            timestamp_ns: u64,
            #[serde(flatten)]
            entries: &'a BTreeMap<&'a str, DiagEntry>,
        }
        let entries = [
            ("angles", true, 3, Some(1.25e-9), None, Some(true), false),
            (
                "fusion",
                false,
                50,
                None,
                Some("singular \"J\""),
                None,
                false,
            ),
            ("lengths", true, 0, Some(f64::NAN), None, Some(false), true),
        ];
        let mut map = BTreeMap::new();
        let mut buf = Vec::new();
        diag_start(&mut buf, 1_700_000_000_000_000_001);
        for (name, converged, iterations, cost, error, fits, flagged) in entries {
            map.insert(
                name,
                DiagEntry {
                    converged,
                    iterations,
                    cost,
                    error: error.map(String::from),
                    fits,
                    outlier: flagged.then(|| OutlierEntry {
                        cable: 2,
                        sensor: "length",
                        residual: 12.75,
                        residuals: Residuals {
                            length: some(&residuals, 0),
                            theta: some(&residuals, 1),
                            phi: some(&residuals, 2),
                        },
                    }),
                },
            );
            diag_entry(
                &mut buf,
                name,
                &DiagFields {
                    converged,
                    iterations,
                    cost,
                    error,
                    fits,
                    outlier: flagged.then_some(Outlier {
                        cable: 2,
                        sensor: "length",
                        residual: 12.75,
                        residuals: &residuals,
                    }),
                },
            );
        }
        diag_end(&mut buf);
        let serde = serde_json::to_vec(&Diag {
            timestamp_ns: 1_700_000_000_000_000_001,
            entries: &map,
        })
        .unwrap();
        assert_eq!(
            String::from_utf8_lossy(&buf),
            String::from_utf8_lossy(&serde)
        );
    }
}
