//! Which `JointState` joints carry which cable measurement, by name pattern.
//!
//! A pattern is a joint name with `<i>` where the cable number goes (1, 2, …), e.g.
//! `cable<i>_length`. Numbers have no leading zeros and start at 1.

use std::collections::BTreeMap;
use std::fmt;

use clap::Args;

/// The default name patterns of the length, θ and φ joints (the robot file's and the
/// `--*-joint` flags' defaults).
pub const DEFAULT_LENGTH_JOINT: &str = "cable<i>_length";
pub const DEFAULT_THETA_JOINT: &str = "cable<i>_theta";
pub const DEFAULT_PHI_JOINT: &str = "cable<i>_phi";

/// The three name patterns.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JointPatterns {
    pub length: String,
    pub theta: String,
    pub phi: String,
}

impl Default for JointPatterns {
    fn default() -> Self {
        Self {
            length: DEFAULT_LENGTH_JOINT.into(),
            theta: DEFAULT_THETA_JOINT.into(),
            phi: DEFAULT_PHI_JOINT.into(),
        }
    }
}

/// A name pattern without exactly one `<i>`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("joint name pattern `{0}` must contain `<i>` exactly once (e.g. `cable<i>_length`)")]
pub struct BadPattern(pub String);

/// Names of the `sensor_msgs/msg/JointState` joints that carry cable measurements; `<i>`
/// stands for the cable number, from 1.
#[derive(Debug, Clone, Args)]
pub struct JointPatternArgs {
    /// Name pattern of the cable-length joints.
    #[arg(long, value_name = "PATTERN", default_value = DEFAULT_LENGTH_JOINT)]
    pub length_joint: String,
    /// Name pattern of the joints of the first cable angle (θ, about the anchor's x axis).
    #[arg(long, value_name = "PATTERN", default_value = DEFAULT_THETA_JOINT)]
    pub theta_joint: String,
    /// Name pattern of the joints of the second cable angle (φ, about the anchor's y axis).
    #[arg(long, value_name = "PATTERN", default_value = DEFAULT_PHI_JOINT)]
    pub phi_joint: String,
}

/// The flags' defaults.
impl Default for JointPatternArgs {
    fn default() -> Self {
        JointPatternArgs {
            length_joint: DEFAULT_LENGTH_JOINT.into(),
            theta_joint: DEFAULT_THETA_JOINT.into(),
            phi_joint: DEFAULT_PHI_JOINT.into(),
        }
    }
}

impl JointPatternArgs {
    /// The patterns, checked.
    pub fn patterns(&self) -> Result<JointPatterns, BadPattern> {
        let p = JointPatterns {
            length: self.length_joint.clone(),
            theta: self.theta_joint.clone(),
            phi: self.phi_joint.clone(),
        };
        p.validate()?;
        Ok(p)
    }
}

/// Where a cable's measurements are in the `name`/`position` arrays.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CableJoints {
    pub length: Option<usize>,
    pub theta: Option<usize>,
    pub phi: Option<usize>,
}

impl fmt::Display for CableJoints {
    /// `length+theta+phi`, with only the measurements present.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<&str> = [
            (self.length, "length"),
            (self.theta, "theta"),
            (self.phi, "phi"),
        ]
        .into_iter()
        .filter_map(|(i, n)| i.map(|_| n))
        .collect();
        f.write_str(&parts.join("+"))
    }
}

/// The joints of one `JointState` name list, matched against the patterns.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CableMap {
    /// By cable number (from 1).
    pub cables: BTreeMap<u32, CableJoints>,
    /// Names that matched no pattern.
    pub unmatched: Vec<String>,
    /// Names that appear more than once (the first occurrence is used).
    pub duplicates: Vec<String>,
}

impl CableMap {
    /// Cable numbers missing between 1 and the largest one found.
    pub fn gaps(&self) -> Vec<u32> {
        let max = self.cables.keys().next_back().copied().unwrap_or(0);
        (1..=max).filter(|i| !self.cables.contains_key(i)).collect()
    }
}

impl JointPatterns {
    /// Checks that each pattern has exactly one `<i>`.
    pub(crate) fn validate(&self) -> Result<(), BadPattern> {
        for p in [&self.length, &self.theta, &self.phi] {
            if p.matches("<i>").count() != 1 {
                return Err(BadPattern(p.clone()));
            }
        }
        Ok(())
    }

    /// Matches joint names; an invalid pattern matches nothing.
    pub fn match_names(&self, names: &[String]) -> CableMap {
        let mut map = CableMap::default();
        let mut seen = std::collections::HashSet::new();
        for (index, name) in names.iter().enumerate() {
            if !seen.insert(name.as_str()) {
                map.duplicates.push(name.clone());
                continue;
            }
            let hit = [&self.length, &self.theta, &self.phi]
                .into_iter()
                .enumerate()
                .find_map(|(k, p)| cable_number(p, name).map(|i| (k, i)));
            match hit {
                Some((kind, cable)) => {
                    let joints = map.cables.entry(cable).or_default();
                    let slot = match kind {
                        0 => &mut joints.length,
                        1 => &mut joints.theta,
                        _ => &mut joints.phi,
                    };
                    slot.get_or_insert(index);
                }
                None => map.unmatched.push(name.clone()),
            }
        }
        map
    }
}

/// The cable number `name` has under `pattern`, if it matches.
fn cable_number(pattern: &str, name: &str) -> Option<u32> {
    let (prefix, suffix) = pattern.split_once("<i>")?;
    if suffix.contains("<i>") {
        return None;
    }
    let digits = name.strip_prefix(prefix)?.strip_suffix(suffix)?;
    if digits.is_empty() || digits.starts_with('0') || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn default_patterns() {
        let p = JointPatterns::default();
        p.validate().unwrap();
        let m = p.match_names(&names(&[
            "cable1_length",
            "cable1_theta",
            "cable2_length",
            "cable2_phi",
            "cable4_length",
            "gripper",
            "cable01_length",
            "cable_length",
            "cable2_length",
        ]));
        assert_eq!(m.cables.len(), 3);
        assert_eq!(
            m.cables[&1],
            CableJoints {
                length: Some(0),
                theta: Some(1),
                phi: None
            }
        );
        assert_eq!(m.cables[&2].to_string(), "length+phi");
        assert_eq!(m.gaps(), vec![3]);
        assert_eq!(
            m.unmatched,
            names(&["gripper", "cable01_length", "cable_length"])
        );
        assert_eq!(m.duplicates, names(&["cable2_length"]));
    }

    #[test]
    fn custom_and_bad_patterns() {
        let p = JointPatterns {
            length: "rho_<i>".into(),
            theta: "th<i>".into(),
            phi: "ph<i>".into(),
        };
        let m = p.match_names(&names(&["rho_12", "th12"]));
        assert_eq!(m.cables[&12].to_string(), "length+theta");
        let bad = JointPatterns {
            length: "rho".into(),
            ..JointPatterns::default()
        };
        assert_eq!(bad.validate(), Err(BadPattern("rho".into())));
    }
}
