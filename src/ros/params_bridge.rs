//! ROS 2 parameters <-> the simulator configuration.
//!
//! Every entry of [`params::specs`] is declared on the node with its current
//! value. ros2-client calls the validator on every set (and once per
//! parameter at start-up, with the declared value), then the set-action,
//! then stores the value. The validator is the only gate: the node is built
//! with `allow_undeclared_parameters(true)` so that unknown names and wrong
//! types reach it and are rejected with a reason that says what is valid
//! (ros2-client's own messages name neither range nor type).
//!
//! The set-action applies the value to the shared [`SimConfig`] and sends the
//! new configuration to the simulation task through a `tokio::sync::watch`
//! channel; the simulation picks it up before its next sample.

use std::sync::{Arc, Mutex, PoisonError};

use ros2_client::{NodeOptions, ParameterValue as RosValue};
use tokio::sync::watch;

use crate::config::params::{self, ParamKind, ParamValue};
use crate::config::SimConfig;

/// The ROS value as a core value; `None` for the types the node never uses
/// (arrays, byte arrays, NOT_SET).
pub fn to_core(v: &RosValue) -> Option<ParamValue> {
    match v {
        RosValue::Boolean(b) => Some(ParamValue::Bool(*b)),
        RosValue::Integer(i) => Some(ParamValue::Integer(*i)),
        RosValue::Double(d) => Some(ParamValue::Double(*d)),
        RosValue::String(s) => Some(ParamValue::String(s.clone())),
        _ => None,
    }
}

/// The core value as a ROS value.
pub fn to_ros(v: &ParamValue) -> RosValue {
    match v {
        ParamValue::Bool(b) => RosValue::Boolean(*b),
        ParamValue::Integer(i) => RosValue::Integer(*i),
        ParamValue::Double(d) => RosValue::Double(*d),
        ParamValue::String(s) => RosValue::String(s.clone()),
    }
}

fn ros_type_name(v: &RosValue) -> &'static str {
    match v {
        RosValue::NotSet => "not-set",
        RosValue::Boolean(_) => "bool",
        RosValue::Integer(_) => "integer",
        RosValue::Double(_) => "double",
        RosValue::String(_) => "string",
        RosValue::ByteArray(_) => "byte-array",
        RosValue::BooleanArray(_) => "bool-array",
        RosValue::IntegerArray(_) => "integer-array",
        RosValue::DoubleArray(_) => "double-array",
        RosValue::StringArray(_) => "string-array",
    }
}

/// Decide whether `name := value` may be set on a node running with `cfg`,
/// and return the value to apply. `Err` carries the reason the caller sees
/// (`SetParametersResult.reason`): it names the parameter, what is valid, the
/// rejected value and the value that stays in force.
///
/// Unlike params files and `-p` (where `5` means `5.0`), a set at run time
/// must keep the parameter's ROS type, as rclcpp/rclpy require: ros2-client
/// stores the value as sent, so an integer accepted for a double parameter
/// would change the parameter's type for every later reader.
pub fn check(cfg: &SimConfig, name: &str, value: &RosValue) -> Result<ParamValue, String> {
    let Some(p) = params::find(name) else {
        // The registry's own message (with a "did you mean" suggestion).
        return Err(params::validate_runtime(cfg, name, &ParamValue::Bool(false))
            .err()
            .unwrap_or_else(|| format!("unknown parameter '{name}'")));
    };
    let current = p.get(cfg);
    let core = to_core(value);
    match &core {
        Some(v) if v.kind() == p.kind => {}
        _ => {
            let got = match &core {
                Some(v) => format!("the {} {v}", v.kind().name()),
                None => format!("a {} value", ros_type_name(value)),
            };
            let hint = match (&core, p.kind) {
                (Some(ParamValue::Integer(i)), ParamKind::Double) => format!(" (send the double {i}.0)"),
                _ => String::new(),
            };
            return Err(format!(
                "{name} must be {} (type {}), got {got}{hint}; keeping {current}",
                p.range_text(),
                p.kind.name()
            ));
        }
    }
    let v = core.unwrap_or(ParamValue::Bool(false));
    params::validate_runtime(cfg, name, &v)?;
    Ok(v)
}

/// The live configuration shared between the parameter callbacks (which run
/// on ros2-client's spinner) and the simulation task.
#[derive(Clone)]
pub struct LiveConfig {
    shared: Arc<Mutex<SimConfig>>,
    tx: Arc<watch::Sender<SimConfig>>,
}

impl LiveConfig {
    pub fn new(cfg: SimConfig) -> (LiveConfig, watch::Receiver<SimConfig>) {
        let (tx, rx) = watch::channel(cfg.clone());
        (LiveConfig { shared: Arc::new(Mutex::new(cfg)), tx: Arc::new(tx) }, rx)
    }

    /// A snapshot of the configuration in force.
    pub fn snapshot(&self) -> SimConfig {
        self.shared.lock().unwrap_or_else(PoisonError::into_inner).clone()
    }

    /// A receiver that sees every accepted change.
    pub fn subscribe(&self) -> watch::Receiver<SimConfig> {
        self.tx.subscribe()
    }

    /// Replace the configuration during start-up, for values the node learns
    /// before it starts simulating (`truth.source = px4`: the origin from
    /// PX4's messages). Start-up-only values included; the receivers see it.
    pub fn set_startup(&self, cfg: SimConfig) {
        let mut shared = self.shared.lock().unwrap_or_else(PoisonError::into_inner);
        *shared = cfg.clone();
        self.tx.send_replace(cfg);
    }

    fn validate(&self, name: &str, value: &RosValue) -> Result<(), String> {
        let cfg = self.shared.lock().unwrap_or_else(PoisonError::into_inner);
        check(&cfg, name, value).map(|_| ())
    }

    /// Apply an accepted value; publish the new configuration if it changed.
    fn apply(&self, name: &str, value: &RosValue) -> Result<(), String> {
        let mut cfg = self.shared.lock().unwrap_or_else(PoisonError::into_inner);
        let v = check(&cfg, name, value)?;
        let mut next = cfg.clone();
        params::apply_runtime(&mut next, name, &v)?;
        if next != *cfg {
            tracing::info!("parameter {name} = {v}");
            *cfg = next.clone();
            // Only fails when every receiver is gone (shutting down).
            self.tx.send_replace(next);
        }
        Ok(())
    }

    /// Declare every parameter with its current value and install the
    /// validator and set-action.
    pub fn declare(&self, mut opts: NodeOptions) -> NodeOptions {
        let cfg = self.snapshot();
        for (name, value) in params::all_values(&cfg) {
            opts = opts.declare_parameter(&name, to_ros(&value));
        }
        let (v, a) = (self.clone(), self.clone());
        opts.allow_undeclared_parameters(true)
            .parameter_validator(Box::new(move |name, value| v.validate(name, value)))
            .parameter_set_action(Box::new(move |name, value| a.apply(name, value)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_values() {
        for v in [ParamValue::Bool(true), ParamValue::Integer(-3), ParamValue::Double(0.25), ParamValue::String("x".into())] {
            assert_eq!(to_core(&to_ros(&v)), Some(v));
        }
        assert_eq!(to_core(&RosValue::NotSet), None);
        assert_eq!(to_core(&RosValue::DoubleArray(vec![1.0])), None);
    }

    #[test]
    fn every_declared_value_passes_its_own_check() {
        // ros2-client validates each declared value at start-up: all must pass.
        let cfg = SimConfig::default();
        for (name, value) in params::all_values(&cfg) {
            check(&cfg, &name, &to_ros(&value)).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn rejections_name_range_and_keep_old_value() {
        let cfg = SimConfig::default();
        let r = check(&cfg, "SIM_GPS_POS_STD", &RosValue::Double(101.0)).unwrap_err();
        assert!(r.contains("SIM_GPS_POS_STD") && r.contains("100") && r.contains("0.2"), "{r}");
        let r = check(&cfg, "SIM_GPS_POS_STD", &RosValue::Double(f64::NAN)).unwrap_err();
        assert!(r.contains("100"), "{r}");
        let r = check(&cfg, "SIM_GPS_POS_STD", &RosValue::String("big".into())).unwrap_err();
        assert!(r.contains("double") && r.contains("100") && r.contains("0.2"), "{r}");
        let r = check(&cfg, "SIM_GPS_POS_STD", &RosValue::Integer(5)).unwrap_err();
        assert!(r.contains("5.0") && r.contains("keeping 0.2"), "{r}");
        let r = check(&cfg, "SIM_GPS_POS_STD", &RosValue::NotSet).unwrap_err();
        assert!(r.contains("not-set"), "{r}");
        let r = check(&cfg, "SIM_GPS_POS_STD", &RosValue::DoubleArray(vec![1.0])).unwrap_err();
        assert!(r.contains("double-array") && r.contains("100"), "{r}");
        let r = check(&cfg, "no_such_param", &RosValue::Double(1.0)).unwrap_err();
        assert!(r.contains("unknown parameter") && r.contains("no_such_param"), "{r}");
        let r = check(&cfg, "SIM_GPS_POS_STD_", &RosValue::Double(1.0)).unwrap_err();
        assert!(r.contains("did you mean"), "{r}");
    }

    #[test]
    fn startup_only_parameters_say_so() {
        let cfg = SimConfig::default();
        let other = if cfg.scenario == "stationary" { "straight_cruise" } else { "stationary" };
        let r = check(&cfg, "scenario", &RosValue::String(other.into())).unwrap_err();
        assert!(r.contains("start-up"), "{r}");
        // Re-setting the value in force is fine (ros2-client does so at start-up).
        check(&cfg, "scenario", &RosValue::String(cfg.scenario.clone())).unwrap();
    }

    #[test]
    fn set_action_publishes_changes_to_the_watch() {
        let (live, mut rx) = LiveConfig::new(SimConfig::default());
        live.apply("SIM_GPS_POS_STD", &RosValue::Double(5.0)).unwrap();
        assert!(rx.has_changed().unwrap());
        assert_eq!(rx.borrow_and_update().gps.pos_std_m, 5.0);
        assert_eq!(live.snapshot().gps.pos_std_m, 5.0);
        // Rejected: nothing changes, nothing is sent.
        assert!(live.apply("SIM_GPS_POS_STD", &RosValue::Double(-1.0)).is_err());
        assert!(!rx.has_changed().unwrap());
        assert_eq!(live.snapshot().gps.pos_std_m, 5.0);
        // Re-applying the same value sends nothing either.
        live.apply("SIM_GPS_POS_STD", &RosValue::Double(5.0)).unwrap();
        assert!(!rx.has_changed().unwrap());
    }
}
