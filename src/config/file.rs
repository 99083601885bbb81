//! The ROS 2 params-file format (`--params-file FILE`):
//!
//! ```yaml
//! /ins_gps_sim:            # or ins_gps_sim, /**, /**/ins_gps_sim, /ns/ins_gps_sim
//!   ros__parameters:
//!     SIM_GPS_POS_STD: 0.2
//!     imu:                 # nested maps flatten to dotted names:
//!       gyro:              #   imu.gyro.x.stddev
//!         x:
//!           stddev: 4.36e-5
//! ```
//!
//! Node sections may also be nested by namespace (`ns: { ins_gps_sim: {
//! ros__parameters: ... } }`), as rcl allows; `*` matches one name segment and
//! `**` any number, as in rcl. Sections for other nodes are ignored, but a
//! file with no section for this node is an error (a typo in the node name
//! would otherwise silently do nothing). Values are applied through the
//! parameter registry ([`super::params`]); unknown names, wrong types and
//! out-of-range values are a [`ConfigError::ParamsFile`] naming the file, the
//! line (found by walking the YAML keys; best effort, block style) and the
//! parameter.

use std::path::Path;

use serde_yaml_ng::Value;

use super::params::{self, fmt_f64, ParamValue};
use super::{ConfigError, SimConfig};

/// The node's default name.
pub const NODE_NAME: &str = "ins_gps_sim";

/// The node's name and namespace (after `-r __node:=` / `-r __ns:=`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeId {
    pub name: String,
    /// Absolute namespace, `/` for the root.
    pub namespace: String,
}

impl Default for NodeId {
    fn default() -> Self {
        Self { name: NODE_NAME.into(), namespace: "/".into() }
    }
}

impl NodeId {
    /// `/ns/name`.
    pub fn fully_qualified(&self) -> String {
        let ns = self.namespace.trim_end_matches('/');
        format!("{ns}/{}", self.name)
    }
}

/// One parameter read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct FileParam {
    /// Dotted name.
    pub name: String,
    pub value: ParamValue,
    /// 1-based line of its key, when found.
    pub line: Option<usize>,
}

/// Read a params file for `node`.
pub fn load_params_file(path: &Path, node: &NodeId) -> Result<Vec<FileParam>, ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { file: file.clone(), source })?;
    parse_params_yaml(&text, &file, node)
}

/// Parse params-file text for `node`; `file` names it in errors.
pub fn parse_params_yaml(text: &str, file: &str, node: &NodeId) -> Result<Vec<FileParam>, ConfigError> {
    let yaml_err = |line: Option<usize>, reason: String| ConfigError::Yaml { file: file.into(), line, col: None, reason };
    let root: Value = serde_yaml_ng::from_str(text).map_err(|e| {
        let loc = e.location();
        ConfigError::Yaml { file: file.into(), line: loc.as_ref().map(|l| l.line()), col: loc.as_ref().map(|l| l.column()), reason: e.to_string() }
    })?;
    let Value::Mapping(map) = root else {
        return Err(yaml_err(None, "expected a mapping '<node name>: ros__parameters: {...}' at the top".into()));
    };
    let mut sections: Vec<(Vec<String>, &Value)> = Vec::new();
    collect_sections(&map, &mut Vec::new(), &mut sections, text, file)?;
    if sections.is_empty() {
        return Err(yaml_err(None, "no 'ros__parameters' section".into()));
    }
    let fq = node.fully_qualified();
    let mut out = Vec::new();
    let mut found = Vec::new();
    for (keys, body) in &sections {
        let pattern = keys.join("/");
        found.push(pattern.clone());
        if !node_matches(&pattern, &fq) {
            continue;
        }
        let mut path = keys.clone();
        path.push("ros__parameters".into());
        let Value::Mapping(m) = body else {
            return Err(yaml_err(locate(text, &path), format!("'{pattern}: ros__parameters' must be a mapping of parameter names to values")));
        };
        flatten(m, &mut path, &mut Vec::new(), &mut out, text, file)?;
    }
    if found.iter().all(|p| !node_matches(p, &fq)) {
        return Err(yaml_err(
            None,
            format!("no section for node '{fq}' (sections here: {}); use {}, {fq} or /**", found.join(", "), node.name),
        ));
    }
    Ok(out)
}

fn key_str(k: &Value) -> Option<String> {
    match k {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        _ => None,
    }
}

fn collect_sections<'a>(
    map: &'a serde_yaml_ng::Mapping,
    prefix: &mut Vec<String>,
    out: &mut Vec<(Vec<String>, &'a Value)>,
    text: &str,
    file: &str,
) -> Result<(), ConfigError> {
    for (k, v) in map {
        let Some(key) = key_str(k) else {
            return Err(ConfigError::Yaml { file: file.into(), line: locate(text, prefix), col: None, reason: "a key is not a string".into() });
        };
        if key == "ros__parameters" {
            if prefix.is_empty() {
                return Err(ConfigError::Yaml { file: file.into(), line: locate(text, &[key]), col: None, reason: "'ros__parameters' must be under a node name, e.g. '/**:' or 'ins_gps_sim:'".into() });
            }
            out.push((prefix.clone(), v));
            continue;
        }
        prefix.push(key.clone());
        match v {
            Value::Mapping(m) => collect_sections(m, prefix, out, text, file)?,
            _ => {
                return Err(ConfigError::Yaml {
                    file: file.into(),
                    line: locate(text, prefix),
                    col: None,
                    reason: format!("'{}' is not a node section; expected '<node name>: ros__parameters: {{...}}'", prefix.join("/")),
                })
            }
        }
        prefix.pop();
    }
    Ok(())
}

fn flatten(
    m: &serde_yaml_ng::Mapping,
    yaml_path: &mut Vec<String>,
    name: &mut Vec<String>,
    out: &mut Vec<FileParam>,
    text: &str,
    file: &str,
) -> Result<(), ConfigError> {
    for (k, v) in m {
        let Some(key) = key_str(k) else {
            return Err(ConfigError::Yaml { file: file.into(), line: locate(text, yaml_path), col: None, reason: "a parameter key is not a string".into() });
        };
        yaml_path.push(key.clone());
        name.push(key);
        let dotted = name.join(".");
        let line = locate(text, yaml_path);
        let bad = |reason: String| ConfigError::ParamsFile { file: file.into(), param: dotted.clone(), line, reason };
        match v {
            Value::Mapping(sub) => flatten(sub, yaml_path, name, out, text, file)?,
            other => {
                let value = yaml_scalar(other).map_err(bad)?;
                out.push(FileParam { name: dotted.clone(), value, line });
            }
        }
        name.pop();
        yaml_path.pop();
    }
    Ok(())
}

/// A YAML scalar as a parameter value (bool, integer, double, string).
pub fn yaml_scalar(v: &Value) -> Result<ParamValue, String> {
    match v {
        Value::Bool(b) => Ok(ParamValue::Bool(*b)),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                Ok(ParamValue::Integer(i))
            } else if n.is_f64() {
                Ok(ParamValue::Double(n.as_f64().unwrap_or(f64::NAN)))
            } else {
                Err(format!("integer {n} is out of the 64-bit signed range"))
            }
        }
        Value::String(s) => Ok(ParamValue::String(s.clone())),
        Value::Null => Err("no value given".into()),
        Value::Sequence(_) => Err("arrays are not supported: no parameter of this node takes one".into()),
        Value::Mapping(_) => Err("a mapping is not a parameter value".into()),
        Value::Tagged(_) => Err("tagged YAML values are not supported".into()),
    }
}

/// Whether a section key (segments joined by '/', leading '/' optional)
/// matches the fully qualified node name, with rcl's `*` / `**` wildcards.
pub fn node_matches(pattern: &str, fq_name: &str) -> bool {
    let p: Vec<&str> = pattern.split('/').filter(|s| !s.is_empty()).collect();
    let n: Vec<&str> = fq_name.split('/').filter(|s| !s.is_empty()).collect();
    fn m(p: &[&str], n: &[&str]) -> bool {
        match p.first() {
            None => n.is_empty(),
            Some(&"**") => (0..=n.len()).any(|k| m(&p[1..], &n[k..])),
            Some(&"*") => !n.is_empty() && m(&p[1..], &n[1..]),
            Some(s) => n.first() == Some(s) && m(&p[1..], &n[1..]),
        }
    }
    m(&p, &n)
}

/// Best-effort 1-based line of the key path `keys` in block-style YAML.
fn locate<S: AsRef<str>>(text: &str, keys: &[S]) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    let mut from = 0usize;
    let mut parent_indent: Option<usize> = None;
    let mut found = None;
    for key in keys {
        let key = key.as_ref();
        let mut hit = None;
        for (i, l) in lines.iter().enumerate().skip(from) {
            let t = l.trim_start();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let indent = l.len() - t.len();
            if let Some(pi) = parent_indent {
                if indent <= pi {
                    break; // left the parent's block
                }
            }
            let bare = t.strip_prefix(key).is_some_and(|r| r.trim_start().starts_with(':'));
            let quoted = [format!("\"{key}\""), format!("'{key}'")].iter().any(|q| t.strip_prefix(q.as_str()).is_some_and(|r| r.trim_start().starts_with(':')));
            if bare || quoted {
                hit = Some((i, indent));
                break;
            }
        }
        let (i, indent) = hit?;
        from = i + 1;
        parent_indent = Some(indent);
        found = Some(i + 1);
    }
    found
}

/// Apply parameters read from `file` to `cfg` in order, through the registry.
pub fn apply_params(cfg: &mut SimConfig, entries: &[FileParam], file: &str) -> Result<(), ConfigError> {
    for e in entries {
        params::apply(cfg, &e.name, &e.value).map_err(|reason| ConfigError::ParamsFile {
            file: file.into(),
            param: e.name.clone(),
            line: e.line,
            reason: super::args::startup_reason(reason),
        })?;
    }
    Ok(())
}

/// A YAML scalar that reads back as exactly `v`.
pub fn yaml_value_text(v: &ParamValue) -> String {
    match v {
        ParamValue::Bool(b) => b.to_string(),
        ParamValue::Integer(i) => i.to_string(),
        ParamValue::Double(x) if x.is_nan() => ".nan".into(),
        ParamValue::Double(x) if x.is_infinite() => if *x > 0.0 { ".inf" } else { "-.inf" }.into(),
        ParamValue::Double(x) => {
            let s = fmt_f64(*x);
            if s.contains(['.', 'e']) {
                s
            } else {
                format!("{s}.0")
            }
        }
        ParamValue::String(s) => format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\"")),
    }
}

/// Write `values` as a params file for the section `node_key` (e.g.
/// `/ins_gps_sim`), nesting dotted names.
pub fn to_params_yaml(values: &[(String, ParamValue)], node_key: &str) -> String {
    let mut s = format!("{node_key}:\n  ros__parameters:\n");
    let mut open: Vec<String> = Vec::new();
    for (name, v) in values {
        let parts: Vec<&str> = name.split('.').collect();
        let (dirs, leaf) = parts.split_at(parts.len() - 1);
        let common = open.iter().zip(dirs).take_while(|(a, b)| a.as_str() == **b).count();
        open.truncate(common);
        for d in &dirs[common..] {
            s.push_str(&format!("{}{d}:\n", "  ".repeat(2 + open.len())));
            open.push((*d).to_string());
        }
        s.push_str(&format!("{}{}: {}\n", "  ".repeat(2 + open.len()), leaf[0], yaml_value_text(v)));
    }
    s
}

/// The whole configuration as a params file for `/ins_gps_sim`.
pub fn config_to_params_yaml(cfg: &SimConfig) -> String {
    to_params_yaml(&params::all_values(cfg), &format!("/{NODE_NAME}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards() {
        assert!(node_matches("/**", "/ins_gps_sim"));
        assert!(node_matches("**", "/a/b/ins_gps_sim"));
        assert!(node_matches("ins_gps_sim", "/ins_gps_sim"));
        assert!(node_matches("/ins_gps_sim", "/ins_gps_sim"));
        assert!(node_matches("/**/ins_gps_sim", "/drone1/ins_gps_sim"));
        assert!(node_matches("/*/ins_gps_sim", "/drone1/ins_gps_sim"));
        assert!(!node_matches("/*/ins_gps_sim", "/ins_gps_sim"));
        assert!(!node_matches("other", "/ins_gps_sim"));
        assert!(!node_matches("ins_gps_sim", "/drone1/ins_gps_sim"));
    }

    #[test]
    fn flattens_and_locates() {
        let text = "/**:\n  ros__parameters:\n    SIM_GPS_JAM: true\n    imu:\n      gyro:\n        x:\n          stddev: 1e-4\n    seed: 3\n";
        let v = parse_params_yaml(text, "f.yaml", &NodeId::default()).unwrap();
        assert_eq!(v[0], FileParam { name: "SIM_GPS_JAM".into(), value: ParamValue::Bool(true), line: Some(3) });
        assert_eq!(v[1], FileParam { name: "imu.gyro.x.stddev".into(), value: ParamValue::Double(1e-4), line: Some(7) });
        assert_eq!(v[2], FileParam { name: "seed".into(), value: ParamValue::Integer(3), line: Some(8) });
    }

    #[test]
    fn yaml_text_reads_back() {
        for x in [0.2, 4.36e-5, 400.0, 1e-12, -3.5e10, 0.0, 1.0 / 3.0] {
            let t = yaml_value_text(&ParamValue::Double(x));
            let back: Value = serde_yaml_ng::from_str(&t).unwrap();
            assert_eq!(yaml_scalar(&back).unwrap(), ParamValue::Double(x), "{t}");
        }
        let t = yaml_value_text(&ParamValue::String("a \"q\" \\ b".into()));
        let back: Value = serde_yaml_ng::from_str(&t).unwrap();
        assert_eq!(yaml_scalar(&back).unwrap(), ParamValue::String("a \"q\" \\ b".into()));
    }
}
