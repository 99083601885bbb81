//! The log filter of the binary, from `RUST_LOG` or ROS's `--log-level`,
//! checked before use: a typo must not silently hide every line.
//!
//! - `--log-level LEVEL` (ROS 2's values, case-insensitive): `debug`, `info`,
//!   `warn`, `error`, `fatal` (= error), `unset` (= the default, info).
//! - `RUST_LOG`: comma-separated directives, each a level (`trace`, `debug`,
//!   `info`, `warn`, `error`, `off`) or `TARGET=LEVEL` (tracing-subscriber's
//!   `EnvFilter` syntax, e.g. `info,rustdds=debug`). A bare word that is not a
//!   level (which `EnvFilter` would read as "everything of target WORD, and
//!   nothing else") is refused.
//!
//! Without either: info for this crate, warn for ros2-client and RustDDS
//! (their info level logs every parameter request), and nothing from
//! ros2-client's `ROS_DISTRO` check, which the node replaces with its own
//! (`ros::env::distro_note`): ros2-client warns when `ROS_DISTRO` is unset
//! and logs an ERROR for `jazzy` telling the user to rebuild with a feature
//! this crate does not have.

/// Quiet defaults for the dependencies (see the module docs).
pub const DEPENDENCY_DEFAULTS: &str = "rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn,ros2_client::distributions=off";

const LEVELS: &[&str] = &["trace", "debug", "info", "warn", "error", "off"];

/// The filter for `RUST_LOG` (if set and not empty, it wins) or
/// `--log-level`; `Err` says which value is wrong and what is valid.
pub fn filter_directives(rust_log: Option<&str>, log_level: Option<&str>) -> Result<String, String> {
    if let Some(f) = rust_log {
        check_rust_log(f)?;
        // ros2-client's ROS_DISTRO check stays off unless asked for by name.
        return Ok(if f.contains("ros2_client::distributions") { f.to_string() } else { format!("{f},ros2_client::distributions=off") });
    }
    let level = match log_level.map(|l| l.trim().to_ascii_lowercase()) {
        None => "info".to_string(),
        Some(l) => match l.as_str() {
            "debug" | "info" | "warn" | "error" => l,
            "fatal" => "error".into(),
            "unset" => "info".into(),
            _ => {
                return Err(format!(
                    "--log-level '{}': must be one of debug, info, warn, error, fatal, unset (or NODE:=LEVEL)",
                    log_level.unwrap_or_default()
                ))
            }
        },
    };
    Ok(format!("{level},{DEPENDENCY_DEFAULTS}"))
}

fn check_rust_log(f: &str) -> Result<(), String> {
    let is_level = |s: &str| LEVELS.contains(&s.trim().to_ascii_lowercase().as_str());
    for d in f.split(',').map(str::trim).filter(|d| !d.is_empty()) {
        let ok = match d.rsplit_once('=') {
            None => is_level(d),
            Some((target, level)) => !target.trim().is_empty() && is_level(level),
        };
        if !ok {
            return Err(format!(
                "RUST_LOG '{f}': directive '{d}' is not a level ({}) or TARGET=LEVEL",
                LEVELS.join(", ")
            ));
        }
    }
    tracing_subscriber::EnvFilter::try_new(f).map(|_| ()).map_err(|e| format!("RUST_LOG '{f}': {e}"))
}

/// Install the subscriber on stderr: colour only when stderr is a terminal
/// (and `NO_COLOR` is unset), so redirected logs carry no escape codes.
pub fn init(directives: &str) {
    use std::io::IsTerminal;
    let ansi = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    let filter = tracing_subscriber::EnvFilter::new(directives);
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_ansi(ansi).init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_values_pass() {
        assert_eq!(filter_directives(None, None).unwrap(), format!("info,{DEPENDENCY_DEFAULTS}"));
        assert!(filter_directives(None, Some("DEBUG")).unwrap().starts_with("debug,"));
        assert!(filter_directives(None, Some("fatal")).unwrap().starts_with("error,"));
        assert!(filter_directives(None, Some("unset")).unwrap().starts_with("info,"));
        assert_eq!(filter_directives(Some("warn,ins_gps_sim=debug"), Some("nonsense")).unwrap(), "warn,ins_gps_sim=debug,ros2_client::distributions=off");
        assert_eq!(filter_directives(Some("info,ros2_client=info"), None).unwrap(), "info,ros2_client=info,ros2_client::distributions=off");
        assert_eq!(filter_directives(Some("info,ros2_client::distributions=info"), None).unwrap(), "info,ros2_client::distributions=info");
    }

    #[test]
    fn bad_values_are_refused_with_the_reason() {
        let e = filter_directives(None, Some("verbose")).unwrap_err();
        assert!(e.contains("--log-level 'verbose'") && e.contains("debug, info, warn, error"), "{e}");
        let e = filter_directives(Some("verbose"), None).unwrap_err();
        assert!(e.contains("RUST_LOG 'verbose'") && e.contains("TARGET=LEVEL"), "{e}");
        let e = filter_directives(Some("info,rustdds=loud"), None).unwrap_err();
        assert!(e.contains("'rustdds=loud'"), "{e}");
        assert!(filter_directives(Some("=debug"), None).is_err());
    }
}
