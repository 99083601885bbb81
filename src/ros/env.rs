//! The ROS 2 environment the node honours itself (ros2-client reads none of
//! it): `ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`, `ROS_AUTOMATIC_DISCOVERY_RANGE`.

use std::net::IpAddr;

use ros2_client::{dds::rustdds::DomainParticipantBuilder, Context, ContextOptions};

/// Largest domain id whose RTPS ports fit the default port mapping
/// (7400 + 250 * id + offsets < 65536).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Where DDS discovery may reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Loopback only (`ROS_LOCALHOST_ONLY=1` or `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`).
    Localhost,
    /// Every interface (the DDS default).
    Subnet,
}

/// The distributions whose rclpy the node is known to talk to: it is built
/// with ros2-client's `kilted` wire types (16-byte GIDs, Kilted's message
/// layouts), which Jazzy shares for every type the node uses.
pub const COMPATIBLE_DISTROS: &[&str] = &["jazzy", "kilted"];

/// What to say about `ROS_DISTRO` at start-up (in place of ros2-client's own
/// check, which warns when it is unset and logs an ERROR for `jazzy`):
/// nothing when unset (the node needs no ROS install) or a compatible
/// distribution, a warning otherwise.
pub fn distro_note(ros_distro: Option<&str>) -> Option<String> {
    let d = ros_distro.map(str::trim).filter(|d| !d.is_empty())?.to_ascii_lowercase();
    if COMPATIBLE_DISTROS.contains(&d.as_str()) {
        return None;
    }
    Some(format!(
        "ROS_DISTRO={d}: this node speaks the wire types of ROS 2 {}; other distributions are not tested with it (Galactic and Humble use 24-byte GIDs in the ROS graph information, this build 16)",
        COMPATIBLE_DISTROS.join(" and ")
    ))
}

/// The parts of the ROS environment that shape the DDS participant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosEnv {
    pub domain_id: u16,
    pub range: DiscoveryRange,
}

impl RosEnv {
    /// Read the process environment.
    pub fn from_env() -> Result<RosEnv, String> {
        Self::from_lookup(|k| std::env::var(k).ok())
    }

    /// Same as [`RosEnv::from_env`] with an explicit variable lookup (testable).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<RosEnv, String> {
        let domain_id = match get("ROS_DOMAIN_ID").map(|s| s.trim().to_string()).filter(|s| !s.is_empty()) {
            None => 0,
            Some(s) => match s.parse::<u16>() {
                Ok(d) if d <= MAX_DOMAIN_ID => d,
                _ => return Err(format!("ROS_DOMAIN_ID must be an integer in [0, {MAX_DOMAIN_ID}]; got '{s}'")),
            },
        };
        let localhost_only = get("ROS_LOCALHOST_ONLY").is_some_and(|s| s.trim() == "1");
        let range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE").map(|s| s.trim().to_ascii_uppercase()).as_deref() {
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            // OFF (no discovery at all) cannot be expressed with RustDDS; loopback is
            // the closest safe setting.
            Some("OFF") => {
                tracing::warn!("ROS_AUTOMATIC_DISCOVERY_RANGE=OFF is not supported; using LOCALHOST");
                DiscoveryRange::Localhost
            }
            Some("SUBNET") | Some("SYSTEM_DEFAULT") => DiscoveryRange::Subnet,
            Some("") | None => {
                if localhost_only {
                    DiscoveryRange::Localhost
                } else {
                    DiscoveryRange::Subnet
                }
            }
            Some(other) => {
                return Err(format!(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE must be one of LOCALHOST, SUBNET, SYSTEM_DEFAULT, OFF; got '{other}'"
                ))
            }
        };
        Ok(RosEnv { domain_id, range })
    }

    /// A ros2-client context on this domain, restricted to loopback when asked.
    pub fn context(&self) -> Result<Context, String> {
        match self.range {
            DiscoveryRange::Localhost => {
                let loopback: [IpAddr; 1] = [IpAddr::from([127, 0, 0, 1])];
                let dp = DomainParticipantBuilder::new(self.domain_id)
                    .with_only_networks(loopback)
                    .build()
                    .map_err(|e| format!("cannot create the DDS participant on domain {}: {e}", self.domain_id))?;
                Context::from_domain_participant(dp).map_err(|e| format!("cannot create the ROS 2 context: {e}"))
            }
            DiscoveryRange::Subnet => Context::with_options(ContextOptions::new().domain_id(self.domain_id))
                .map_err(|e| format!("cannot create the ROS 2 context on domain {}: {e}", self.domain_id)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_distro_notes() {
        for d in [None, Some(""), Some("jazzy"), Some("kilted"), Some("Kilted")] {
            assert_eq!(distro_note(d), None, "{d:?}");
        }
        let n = distro_note(Some("humble")).unwrap();
        assert!(n.contains("humble") && n.contains("jazzy and kilted"), "{n}");
    }
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> Result<RosEnv, String> {
        let m: HashMap<String, String> = pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        RosEnv::from_lookup(|k| m.get(k).cloned())
    }

    #[test]
    fn defaults_domain_zero_subnet() {
        assert_eq!(env(&[]).unwrap(), RosEnv { domain_id: 0, range: DiscoveryRange::Subnet });
    }

    #[test]
    fn domain_and_localhost() {
        let e = env(&[("ROS_DOMAIN_ID", "42"), ("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!(e, RosEnv { domain_id: 42, range: DiscoveryRange::Localhost });
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost")]).unwrap();
        assert_eq!(e.range, DiscoveryRange::Localhost);
        // The newer variable wins over the deprecated one.
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"), ("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!(e.range, DiscoveryRange::Subnet);
    }

    #[test]
    fn bad_values_are_errors_naming_the_variable() {
        assert!(env(&[("ROS_DOMAIN_ID", "abc")]).unwrap_err().contains("ROS_DOMAIN_ID"));
        assert!(env(&[("ROS_DOMAIN_ID", "233")]).unwrap_err().contains("[0, 232]"));
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "MOON")]).unwrap_err().contains("ROS_AUTOMATIC_DISCOVERY_RANGE"));
    }
}
