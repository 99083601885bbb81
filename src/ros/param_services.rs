//! The six `rcl_interfaces` parameter services, served by the node itself.
//!
//! ros2-client's spinner would serve them too, but it answers
//! `describe_parameters` with "(description missing)", no ranges and
//! `read_only = false` for everything, and it accepts any boolean for
//! `use_sim_time` without asking the validator (so a start-up-only parameter
//! read back a value not in effect). Its spinner also always opens a `/clock`
//! reader typed `builtin_interfaces/Time`, which never matches a ROS 2
//! `/clock` writer and, beside our `rosgraph_msgs/Clock` reader, makes RustDDS
//! log "Inconsistent topic update ... Clock_" as an ERROR. The node therefore
//! runs no spinner; this module serves the services with the same names,
//! types and QoS, and keeps ros2-client's parameter store as the one place
//! values live (so `/parameter_events` is published as before):
//!
//! - get / get_parameter_types / list: from the store (rclcpp semantics for
//!   `list`'s prefixes and depth);
//! - set / set_parameters_atomically: every value goes through
//!   [`params_bridge::check`] first (with `use_sim_time` too), then the
//!   store's `set_parameter`, which calls the same validator and set-action;
//!   an atomic set is checked as a whole (each value against the
//!   configuration with the previous ones applied) before any is applied;
//! - describe: from the parameter registry ([`descriptor`]).

use std::sync::Arc;

use futures::StreamExt;
use ros2_client::{
    parameters::{raw, ParameterValue as RosValue},
    qos::History,
    rcl_interfaces as ri, Name, Node, QosProfile, Server, ServiceMapping, ServiceTypeName,
};

use super::params_bridge::{self, LiveConfig};
use crate::config::params::{self, Check, ParamKind};

type Srv<Req, Resp> = Server<Req, Resp>;

/// The six servers.
pub struct ParamServices {
    get: Srv<ri::GetParametersRequest, ri::GetParametersResponse>,
    types: Srv<ri::GetParameterTypesRequest, ri::GetParameterTypesResponse>,
    set: Srv<ri::SetParametersRequest, ri::SetParametersResponse>,
    set_atomic: Srv<ri::SetParametersRequest, ri::SetParametersAtomicallyResponse>,
    list: Srv<ri::ListParametersRequest, ri::ListParametersResponse>,
    describe: Srv<ri::DescribeParametersRequest, ri::DescribeParametersResponse>,
    live: LiveConfig,
}

fn make<Req, Resp>(node: &mut Node, name: &str) -> Result<Srv<Req, Resp>, String>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    // ros2-client's own choice for these services (and rclcpp's depth).
    let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
    let fq = node.fully_qualified_name();
    let srv_name = Name::new(&fq, name).map_err(|e| format!("service name {fq}/{name}: {e:?}"))?;
    let ty = match name {
        "get_parameters" => "GetParameters",
        "get_parameter_types" => "GetParameterTypes",
        "set_parameters" => "SetParameters",
        "set_parameters_atomically" => "SetParametersAtomically",
        "list_parameters" => "ListParameters",
        _ => "DescribeParameters",
    };
    node.create_server(ServiceMapping::Enhanced, &srv_name, &ServiceTypeName::new("rcl_interfaces", ty), qos.clone(), qos)
        .map_err(|e| format!("cannot create the {name} service: {e:?}"))
}

impl ParamServices {
    pub fn new(node: &mut Node, live: LiveConfig) -> Result<ParamServices, String> {
        Ok(ParamServices {
            get: make(node, "get_parameters")?,
            types: make(node, "get_parameter_types")?,
            set: make(node, "set_parameters")?,
            set_atomic: make(node, "set_parameters_atomically")?,
            list: make(node, "list_parameters")?,
            describe: make(node, "describe_parameters")?,
            live,
        })
    }

    /// Serve requests until the task is aborted.
    pub async fn run(self, node: Arc<Node>) {
        let mut get = self.get.receive_request_stream();
        let mut types = self.types.receive_request_stream();
        let mut set = self.set.receive_request_stream();
        let mut set_atomic = self.set_atomic.receive_request_stream();
        let mut list = self.list.receive_request_stream();
        let mut describe = self.describe.receive_request_stream();
        let warn = |what: &str, e: &dyn std::fmt::Debug| tracing::warn!("{what}: {e:?}");
        loop {
            futures::select! {
                r = get.select_next_some() => match r {
                    Ok((id, req)) => {
                        let values = req.names.iter().map(|n| node.get_parameter(n).unwrap_or(RosValue::NotSet).into()).collect();
                        if let Err(e) = self.get.async_send_response(id, ri::GetParametersResponse { values }).await { warn("get_parameters response", &e) }
                    }
                    Err(e) => warn("get_parameters request", &e),
                },
                r = types.select_next_some() => match r {
                    Ok((id, req)) => {
                        let values = req.names.iter().map(|n| RosValue::to_parameter_type_raw(&node.get_parameter(n).unwrap_or(RosValue::NotSet))).collect();
                        if let Err(e) = self.types.async_send_response(id, ri::GetParameterTypesResponse { values }).await { warn("get_parameter_types response", &e) }
                    }
                    Err(e) => warn("get_parameter_types request", &e),
                },
                r = set.select_next_some() => match r {
                    Ok((id, req)) => {
                        let results = req.parameter.into_iter().map(|p| {
                            let p = ros2_client::Parameter::from(p);
                            self.set_one(&node, &p.name, p.value).into()
                        }).collect();
                        if let Err(e) = self.set.async_send_response(id, ri::SetParametersResponse { results }).await { warn("set_parameters response", &e) }
                    }
                    Err(e) => warn("set_parameters request", &e),
                },
                r = set_atomic.select_next_some() => match r {
                    Ok((id, req)) => {
                        let ps: Vec<ros2_client::Parameter> = req.parameter.into_iter().map(ros2_client::Parameter::from).collect();
                        let result = self.set_atomically(&node, ps).into();
                        if let Err(e) = self.set_atomic.async_send_response(id, ri::SetParametersAtomicallyResponse { result }).await { warn("set_parameters_atomically response", &e) }
                    }
                    Err(e) => warn("set_parameters_atomically request", &e),
                },
                r = list.select_next_some() => match r {
                    Ok((id, req)) => {
                        let result = list_names(&node.list_parameters(), &req.prefixes, req.depth);
                        if let Err(e) = self.list.async_send_response(id, ri::ListParametersResponse { result }).await { warn("list_parameters response", &e) }
                    }
                    Err(e) => warn("list_parameters request", &e),
                },
                r = describe.select_next_some() => match r {
                    Ok((id, req)) => {
                        let values = req.names.iter().map(|n| descriptor(n, node.get_parameter(n).as_ref())).collect();
                        if let Err(e) = self.describe.async_send_response(id, ri::DescribeParametersResponse { values }).await { warn("describe_parameters response", &e) }
                    }
                    Err(e) => warn("describe_parameters request", &e),
                },
            }
        }
    }

    fn set_one(&self, node: &Node, name: &str, value: RosValue) -> Result<(), String> {
        // Our check first: ros2-client's store would take any boolean for
        // use_sim_time without asking the validator.
        params_bridge::check(&self.live.snapshot(), name, &value)?;
        node.set_parameter(name, value)
    }

    fn set_atomically(&self, node: &Node, ps: Vec<ros2_client::Parameter>) -> Result<(), String> {
        // All or nothing: check each value against the configuration with the
        // previous ones applied (so `noaid_timeout_s` and
        // `dead_reckoning_timeout_s` can move together), then apply.
        let mut cfg = self.live.snapshot();
        for p in &ps {
            let v = params_bridge::check(&cfg, &p.name, &p.value)?;
            params::apply_runtime(&mut cfg, &p.name, &v)?;
        }
        for p in ps {
            node.set_parameter(&p.name, p.value)?;
        }
        Ok(())
    }
}

/// `ListParameters` with rclcpp's semantics: with no prefixes, names with
/// fewer than `depth` dots (0 = any); else names equal to a prefix or under
/// `prefix.` within `depth` further levels; plus the distinct namespaces.
pub fn list_names(names: &[String], prefixes: &[String], depth: u64) -> ri::ListParametersResult {
    let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
    let mut out = ri::ListParametersResult { names: vec![], prefixes: vec![] };
    for name in names {
        let all = prefixes.is_empty() && within(name);
        let under = prefixes.iter().any(|p| name == p || name.strip_prefix(p.as_str()).and_then(|r| r.strip_prefix('.')).is_some_and(|r| within(&format!(".{r}"))));
        if all || under {
            out.names.push(name.clone());
            if let Some((ns, _)) = name.rsplit_once('.') {
                if !out.prefixes.iter().any(|p| p == ns) {
                    out.prefixes.push(ns.to_string());
                }
            }
        }
    }
    out
}

fn type_code(k: ParamKind) -> u8 {
    match k {
        ParamKind::Bool => raw::ParameterType::BOOL,
        ParamKind::Integer => raw::ParameterType::INTEGER,
        ParamKind::Double => raw::ParameterType::DOUBLE,
        ParamKind::String => raw::ParameterType::STRING,
    }
}

/// The descriptor of `name` from the registry: description with the unit,
/// the valid values, the numeric range, and `read_only` for start-up-only
/// parameters. A name the registry does not know gets ros2-client's answer
/// (its type, or NOT_SET when absent).
pub fn descriptor(name: &str, value: Option<&RosValue>) -> raw::ParameterDescriptor {
    let Some(p) = params::find(name) else {
        return raw::ParameterDescriptor {
            name: name.into(),
            r#type: value.map_or(raw::ParameterType::NOT_SET, RosValue::to_parameter_type_raw),
            description: if value.is_some() { "not a parameter of this node (set while undeclared parameters are allowed)".into() } else { "unknown parameter".into() },
            additional_constraints: String::new(),
            read_only: false,
            dynamic_typing: false,
            floating_point_range: vec![],
            integer_range: vec![],
        };
    };
    let unit = if p.unit.is_empty() { String::new() } else { format!(" [{}]", p.unit) };
    let when = if p.runtime { "Can be changed while the node runs." } else { "Start-up only: set it in a params file or with -p NAME:=VALUE; a change while running is refused." };
    let (floating_point_range, integer_range) = match &p.check {
        Check::Float { lo, hi } => (vec![raw::FloatingPointRange { from_value: *lo, to_value: *hi, step: 0.0 }], vec![]),
        Check::Int { lo, hi } => (vec![], vec![raw::IntegerRange { from_value: *lo, to_value: *hi, step: 0 }]),
        _ => (vec![], vec![]),
    };
    raw::ParameterDescriptor {
        name: name.into(),
        r#type: type_code(p.kind),
        description: format!("{}{unit}. {when}", p.description),
        additional_constraints: format!("Valid values: {}.", p.range_text()),
        read_only: !p.runtime,
        dynamic_typing: false,
        floating_point_range,
        integer_range,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptors_carry_description_unit_range_and_read_only() {
        let d = descriptor("SIM_GPS_POS_STD", None);
        assert_eq!(d.r#type, raw::ParameterType::DOUBLE);
        assert!(d.description.contains("[m]") && d.description.contains("horizontal position noise"), "{}", d.description);
        assert_eq!((d.floating_point_range[0].from_value, d.floating_point_range[0].to_value), (0.0, 100.0));
        assert!(!d.read_only && d.integer_range.is_empty());
        let d = descriptor("SIM_GPS_USED", None);
        assert_eq!((d.integer_range[0].from_value, d.integer_range[0].to_value), (0, 50));
        for n in ["use_sim_time", "scenario", "seed", "truth.timeout_s"] {
            let d = descriptor(n, None);
            assert!(d.read_only && d.description.contains("Start-up only"), "{n}: {}", d.description);
        }
        assert!(descriptor("ins.gps.quality_checks", None).additional_constraints.contains("true or false"));
        assert_eq!(descriptor("nope", None).r#type, raw::ParameterType::NOT_SET);
    }

    #[test]
    fn list_follows_rclcpp() {
        let names: Vec<String> = ["a", "ins.gps.x", "ins.states", "seed"].iter().map(|s| s.to_string()).collect();
        let all = list_names(&names, &[], 0);
        assert_eq!(all.names.len(), 4);
        assert_eq!(all.prefixes, vec!["ins.gps".to_string(), "ins".to_string()]);
        let top = list_names(&names, &[], 1);
        assert_eq!(top.names, vec!["a".to_string(), "seed".to_string()]);
        // Depth counts the dots after the prefix (rclcpp): ".states" is 1.
        assert!(list_names(&names, &["ins".to_string()], 1).names.is_empty());
        let ins = list_names(&names, &["ins".to_string()], 2);
        assert_eq!(ins.names, vec!["ins.states".to_string()]);
        assert_eq!(list_names(&names, &["ins".to_string()], 0).names.len(), 2);
    }
}
