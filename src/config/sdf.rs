//! Reading Gazebo SDF noise blocks (`<sensor type="imu">`, `<sensor type="navsat">`).
//!
//! Accepts a bare `<sensor type="imu">` element (such as `params/x500_imu.sdf`,
//! the block of Hybrid Navigation System Part 3 section 4), or any SDF document that contains one: a
//! `model.sdf`, a world file. The noise elements follow sdformat's
//! `noise.sdf` and gz-sensors' use of them (interfaces.md section 1):
//!
//! ```text
//! <noise type="none|gaussian|gaussian_quantized">
//!   <mean/> <stddev/> <bias_mean/> <bias_stddev/> <dynamic_bias_stddev/>
//!   <dynamic_bias_correlation_time/> <precision/>
//! </noise>
//! ```
//!
//! under `imu/angular_velocity/{x,y,z}` [rad/s] and
//! `imu/linear_acceleration/{x,y,z}` [m/s^2]; `update_rate` [Hz] is the IMU
//! rate. Type `none` means no noise on that axis, whatever values it holds
//! (as gz-sensors). An axis without a `<noise>` is noise-free. A
//! `precision` above zero quantizes the output (interfaces.md: gz-sensors
//! quantizes whenever precision is non-zero).
//!
//! **NavSat** (optional): a `<sensor type="navsat">` (or the older `gps`) in
//! the same document, preferably in the same `<model>` as the IMU, gives the
//! GPS noise: `position_sensing/horizontal/noise/stddev` -> `SIM_GPS_POS_STD`,
//! `position_sensing/vertical` -> `SIM_GPS_ALT_STD`,
//! `velocity_sensing/horizontal` -> `SIM_GPS_VXY_STD`,
//! `velocity_sensing/vertical` -> `SIM_GPS_VZ_STD`, all read as metres and
//! m/s as the SDF specification says (gz-sensors applies the horizontal value
//! in degrees, gz-sensors#325; we do not repeat that). Only `stddev` maps onto
//! the GPS model; other non-zero navsat noise elements produce a warning.
//! Only values that are present override the GPS defaults (the upstream x500
//! navsat has no noise block, which must not zero PX4's defaults). A navsat
//! `update_rate` sets the GPS rate.
//!
//! Every problem is a [`ConfigError::Sdf`] naming the file, the element path
//! from the document root, its line:column, and the reason.

use std::path::Path;

use roxmltree::{Document, Node};

use super::{ConfigError, GpsConfig, ImuModelConfig, NoiseParams};

/// Valid IMU rate range [Hz] (the `imu_rate_hz` parameter's range).
pub const IMU_RATE_RANGE_HZ: (f64, f64) = (1.0, 2000.0);
/// Valid GPS rate range [Hz] (the `gps_rate_hz` parameter's range).
pub const GPS_RATE_RANGE_HZ: (f64, f64) = (0.1, 50.0);
/// Valid GPS noise standard deviation range [m or m/s] (`SIM_GPS_*_STD`).
pub const GPS_STD_RANGE: (f64, f64) = (0.0, 100.0);

/// The IMU sensor read from an SDF document.
#[derive(Debug, Clone, PartialEq)]
pub struct SdfImu {
    /// The sensor's `name` attribute (empty if none).
    pub name: String,
    /// `<update_rate>` [Hz], if given.
    pub update_rate_hz: Option<f64>,
    /// Noise per axis; the deterministic MEMS errors (not expressible in SDF)
    /// are zero.
    pub imu: ImuModelConfig,
}

/// GPS noise read from a navsat sensor. `None` = not given in the file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SdfNavSat {
    pub name: String,
    pub update_rate_hz: Option<f64>,
    /// position_sensing/horizontal stddev [m].
    pub pos_horizontal_std_m: Option<f64>,
    /// position_sensing/vertical stddev [m].
    pub pos_vertical_std_m: Option<f64>,
    /// velocity_sensing/horizontal stddev [m/s].
    pub vel_horizontal_std_m_s: Option<f64>,
    /// velocity_sensing/vertical stddev [m/s].
    pub vel_vertical_std_m_s: Option<f64>,
}

impl SdfNavSat {
    /// Override the GPS noise values present in the file.
    pub fn apply_to(&self, gps: &mut GpsConfig) {
        if let Some(v) = self.pos_horizontal_std_m {
            gps.pos_std_m = v;
        }
        if let Some(v) = self.pos_vertical_std_m {
            gps.alt_std_m = v;
        }
        if let Some(v) = self.vel_horizontal_std_m_s {
            gps.vxy_std_m_s = v;
        }
        if let Some(v) = self.vel_vertical_std_m_s {
            gps.vz_std_m_s = v;
        }
    }
}

/// What an SDF document yields.
#[derive(Debug, Clone, PartialEq)]
pub struct SdfSensors {
    pub imu: SdfImu,
    pub navsat: Option<SdfNavSat>,
    /// Things that were accepted but ignored, for the log.
    pub warnings: Vec<String>,
}

/// Read an SDF file. `sensor_name` selects the IMU sensor when the file holds
/// several.
pub fn load_sdf(path: &Path, sensor_name: Option<&str>) -> Result<SdfSensors, ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { file: file.clone(), source })?;
    parse_sdf(&text, &file, sensor_name)
}

/// Parse SDF text; `file` is the name used in error messages.
pub fn parse_sdf(text: &str, file: &str, sensor_name: Option<&str>) -> Result<SdfSensors, ConfigError> {
    let doc = Document::parse(text).map_err(|e| {
        let pos = e.pos();
        ConfigError::Sdf { file: file.into(), element: "document".into(), line: pos.row, col: pos.col, reason: format!("not well-formed XML: {e}") }
    })?;
    let ctx = Ctx { file, doc: &doc };
    let mut warnings = Vec::new();

    let imus: Vec<Node> = sensors_of_type(&doc, &["imu"]);
    let imu_node = match (imus.len(), sensor_name.filter(|s| !s.is_empty())) {
        (0, _) => {
            return Err(ctx.err(doc.root_element(), "no <sensor type=\"imu\"> element in this file".into()));
        }
        (_, Some(want)) => match imus.iter().find(|n| n.attribute("name") == Some(want)) {
            Some(n) => *n,
            None => {
                return Err(ctx.err(doc.root_element(), format!("no IMU sensor named '{want}'; IMU sensors here: {}", ctx.list(&imus))));
            }
        },
        (1, None) => imus[0],
        (_, None) => {
            return Err(ctx.err(
                doc.root_element(),
                format!("{} IMU sensors in this file ({}); choose one with imu_sdf_sensor", imus.len(), ctx.list(&imus)),
            ));
        }
    };
    let imu = ctx.parse_imu_sensor(imu_node, &mut warnings)?;

    let navs = sensors_of_type(&doc, &["navsat", "gps"]);
    let navsat = match navs.len() {
        0 => None,
        1 => Some(ctx.parse_navsat_sensor(navs[0], &mut warnings)?),
        _ => {
            let model = nearest_model(imu_node);
            let same: Vec<Node> = navs.iter().copied().filter(|n| model.is_some() && nearest_model(*n) == model).collect();
            if same.len() == 1 {
                Some(ctx.parse_navsat_sensor(same[0], &mut warnings)?)
            } else {
                warnings.push(format!(
                    "{file}: {} navsat sensors ({}) and none unambiguously beside the IMU; GPS noise left unchanged",
                    navs.len(),
                    ctx.list(&navs)
                ));
                None
            }
        }
    };
    Ok(SdfSensors { imu, navsat, warnings })
}

/// Write an IMU model's noise as a bare `<sensor type="imu">` block (the
/// deterministic MEMS errors have no SDF form and are not written).
pub fn imu_sdf_block(name: &str, update_rate_hz: f64, imu: &ImuModelConfig) -> String {
    let mut s = format!("<sensor name=\"{name}\" type=\"imu\">\n  <always_on>1</always_on>\n  <update_rate>{update_rate_hz:?}</update_rate>\n  <imu>\n");
    for (group, axes) in [("angular_velocity", &imu.gyro), ("linear_acceleration", &imu.accel)] {
        s.push_str(&format!("    <{group}>\n"));
        for (axis, p) in ["x", "y", "z"].iter().zip(axes.iter()) {
            let ty = if p.precision > 0.0 { "gaussian_quantized" } else { "gaussian" };
            s.push_str(&format!("      <{axis}>\n        <noise type=\"{ty}\">\n"));
            for (tag, v) in noise_fields(p) {
                s.push_str(&format!("          <{tag}>{v:?}</{tag}>\n"));
            }
            s.push_str(&format!("        </noise>\n      </{axis}>\n"));
        }
        s.push_str(&format!("    </{group}>\n"));
    }
    s.push_str("  </imu>\n</sensor>\n");
    s
}

fn noise_fields(p: &NoiseParams) -> [(&'static str, f64); 7] {
    [
        ("mean", p.mean),
        ("stddev", p.stddev),
        ("bias_mean", p.bias_mean),
        ("bias_stddev", p.bias_stddev),
        ("dynamic_bias_stddev", p.dynamic_bias_stddev),
        ("dynamic_bias_correlation_time", p.dynamic_bias_correlation_time),
        ("precision", p.precision),
    ]
}

fn sensors_of_type<'a, 'i>(doc: &'a Document<'i>, types: &[&str]) -> Vec<Node<'a, 'i>> {
    doc.descendants()
        .filter(|n| n.is_element() && n.tag_name().name() == "sensor" && n.attribute("type").is_some_and(|t| types.contains(&t)))
        .collect()
}

fn nearest_model<'a, 'i>(n: Node<'a, 'i>) -> Option<roxmltree::NodeId> {
    n.ancestors().find(|a| a.is_element() && a.tag_name().name() == "model").map(|a| a.id())
}

fn elements<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

struct Ctx<'f, 'd, 'i> {
    file: &'f str,
    doc: &'d Document<'i>,
}

impl Ctx<'_, '_, '_> {
    fn err(&self, node: Node, reason: String) -> ConfigError {
        let pos = self.doc.text_pos_at(node.range().start);
        ConfigError::Sdf { file: self.file.into(), element: path_of(node), line: pos.row, col: pos.col, reason }
    }

    fn list(&self, nodes: &[Node]) -> String {
        nodes
            .iter()
            .map(|n| format!("'{}' at line {}", n.attribute("name").unwrap_or(""), self.doc.text_pos_at(n.range().start).row))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The text of a leaf element as a finite number.
    fn number(&self, node: Node) -> Result<f64, ConfigError> {
        if let Some(c) = elements(node).next() {
            return Err(self.err(c, format!("unexpected element <{}> inside <{}>, which holds a number", c.tag_name().name(), node.tag_name().name())));
        }
        let text: String = node.children().filter(|c| c.is_text()).filter_map(|c| c.text()).collect();
        let t = text.trim();
        if t.is_empty() {
            return Err(self.err(node, "empty: a number is required".into()));
        }
        let v: f64 = t.parse().map_err(|_| self.err(node, format!("'{t}' is not a number")))?;
        if !v.is_finite() {
            return Err(self.err(node, format!("'{t}' is not a finite number")));
        }
        Ok(v)
    }

    fn unique_children<'a, 'i>(&self, node: Node<'a, 'i>, allowed: &[&str], hint: &str) -> Result<Vec<Node<'a, 'i>>, ConfigError> {
        let mut seen: Vec<&str> = Vec::new();
        let mut out = Vec::new();
        for c in elements(node) {
            let name = c.tag_name().name();
            if !allowed.contains(&name) {
                return Err(self.err(
                    c,
                    format!("unknown element <{name}> in <{}> (expected {}){hint}", node.tag_name().name(), allowed.join(", ")),
                ));
            }
            if seen.contains(&name) {
                return Err(self.err(c, format!("<{name}> given twice in <{}>", node.tag_name().name())));
            }
            seen.push(name);
            out.push(c);
        }
        Ok(out)
    }

    fn parse_noise(&self, node: Node) -> Result<NoiseParams, ConfigError> {
        let ty = match node.attribute("type") {
            Some(t) => t,
            None => return Err(self.err(node, "missing attribute type (none, gaussian or gaussian_quantized)".into())),
        };
        if !["none", "gaussian", "gaussian_quantized"].contains(&ty) {
            return Err(self.err(node, format!("unknown noise type '{ty}' (expected none, gaussian or gaussian_quantized)")));
        }
        let mut p = NoiseParams::default();
        let allowed = ["mean", "stddev", "bias_mean", "bias_stddev", "dynamic_bias_stddev", "dynamic_bias_correlation_time", "precision"];
        for c in self.unique_children(node, &allowed, "")? {
            let name = c.tag_name().name();
            let v = self.number(c)?;
            let non_negative = !matches!(name, "mean" | "bias_mean");
            if non_negative && v < 0.0 {
                return Err(self.err(c, format!("{name} must be >= 0, got {v}")));
            }
            match name {
                "mean" => p.mean = v,
                "stddev" => p.stddev = v,
                "bias_mean" => p.bias_mean = v,
                "bias_stddev" => p.bias_stddev = v,
                "dynamic_bias_stddev" => p.dynamic_bias_stddev = v,
                "dynamic_bias_correlation_time" => p.dynamic_bias_correlation_time = v,
                _ => p.precision = v,
            }
        }
        if ty == "none" {
            return Ok(NoiseParams::default());
        }
        Ok(p)
    }

    /// `<x>/<y>/<z>` each holding one `<noise>`.
    fn parse_axes(&self, node: Node) -> Result<[NoiseParams; 3], ConfigError> {
        let mut out = [NoiseParams::default(); 3];
        for axis in self.unique_children(node, &["x", "y", "z"], "")? {
            let i = match axis.tag_name().name() {
                "x" => 0,
                "y" => 1,
                _ => 2,
            };
            for n in self.unique_children(axis, &["noise"], "")? {
                out[i] = self.parse_noise(n)?;
            }
        }
        Ok(out)
    }

    fn update_rate(&self, sensor: Node, range: (f64, f64)) -> Result<Option<f64>, ConfigError> {
        let nodes: Vec<Node> = elements(sensor).filter(|c| c.tag_name().name() == "update_rate").collect();
        match nodes.as_slice() {
            [] => Ok(None),
            [n] => {
                let v = self.number(*n)?;
                if !(range.0..=range.1).contains(&v) {
                    return Err(self.err(*n, format!("update_rate must be in [{}, {}] Hz, got {v}", range.0, range.1)));
                }
                Ok(Some(v))
            }
            [_, n, ..] => Err(self.err(*n, "<update_rate> given twice in <sensor>".into())),
        }
    }

    fn parse_imu_sensor(&self, sensor: Node, warnings: &mut Vec<String>) -> Result<SdfImu, ConfigError> {
        let update_rate_hz = self.update_rate(sensor, IMU_RATE_RANGE_HZ)?;
        let mut imu = ImuModelConfig::default();
        let blocks: Vec<Node> = elements(sensor).filter(|c| c.tag_name().name() == "imu").collect();
        if blocks.len() > 1 {
            return Err(self.err(blocks[1], "<imu> given twice in <sensor>".into()));
        }
        match blocks.first() {
            None => warnings.push(format!("{}: IMU sensor '{}' has no <imu> noise block: noise-free", self.file, sensor.attribute("name").unwrap_or(""))),
            Some(block) => {
                let allowed = ["angular_velocity", "linear_acceleration", "orientation_reference_frame", "enable_orientation"];
                let hint = " (the SDF 1.4 form <imu><noise> is not supported; give angular_velocity/linear_acceleration x/y/z noise)";
                for c in self.unique_children(*block, &allowed, hint)? {
                    match c.tag_name().name() {
                        "angular_velocity" => imu.gyro = self.parse_axes(c)?,
                        "linear_acceleration" => imu.accel = self.parse_axes(c)?,
                        _ => {}
                    }
                }
            }
        }
        Ok(SdfImu { name: sensor.attribute("name").unwrap_or("").into(), update_rate_hz, imu })
    }

    fn parse_navsat_sensor(&self, sensor: Node, warnings: &mut Vec<String>) -> Result<SdfNavSat, ConfigError> {
        let mut nav = SdfNavSat {
            name: sensor.attribute("name").unwrap_or("").into(),
            update_rate_hz: self.update_rate(sensor, GPS_RATE_RANGE_HZ)?,
            ..SdfNavSat::default()
        };
        let blocks: Vec<Node> = elements(sensor).filter(|c| matches!(c.tag_name().name(), "navsat" | "gps")).collect();
        if blocks.len() > 1 {
            return Err(self.err(blocks[1], "navsat block given twice in <sensor>".into()));
        }
        let Some(block) = blocks.first() else { return Ok(nav) };
        for sensing in self.unique_children(*block, &["position_sensing", "velocity_sensing"], "")? {
            for dir in self.unique_children(sensing, &["horizontal", "vertical"], "")? {
                for n in self.unique_children(dir, &["noise"], "")? {
                    let p = self.parse_noise(n)?;
                    let has_stddev = elements(n).any(|c| c.tag_name().name() == "stddev") || n.attribute("type") == Some("none");
                    if p.mean != 0.0 || p.bias_mean != 0.0 || p.bias_stddev != 0.0 || p.dynamic_bias_stddev != 0.0 || p.precision != 0.0 {
                        warnings.push(format!(
                            "{}: {}: only stddev is used by the GPS model; mean, bias and precision are ignored",
                            self.file,
                            path_of(n)
                        ));
                    }
                    if !has_stddev {
                        continue;
                    }
                    if p.stddev > GPS_STD_RANGE.1 {
                        return Err(self.err(n, format!("stddev must be in [0, {}], got {}", GPS_STD_RANGE.1, p.stddev)));
                    }
                    let slot = match (sensing.tag_name().name(), dir.tag_name().name()) {
                        ("position_sensing", "horizontal") => &mut nav.pos_horizontal_std_m,
                        ("position_sensing", _) => &mut nav.pos_vertical_std_m,
                        (_, "horizontal") => &mut nav.vel_horizontal_std_m_s,
                        _ => &mut nav.vel_vertical_std_m_s,
                    };
                    *slot = Some(p.stddev);
                }
            }
        }
        Ok(nav)
    }
}

/// Element names from the document root down to `node`, joined with '/'.
fn path_of(node: Node) -> String {
    let mut names: Vec<&str> = node.ancestors().filter(|a| a.is_element()).map(|a| a.tag_name().name()).collect();
    names.reverse();
    names.join("/")
}

#[cfg(test)]
mod tests {
    use super::*;

    const BLOCK: &str = r#"<sensor name="imu_sensor" type="imu">
  <update_rate>200</update_rate>
  <imu>
    <angular_velocity>
      <x><noise type="gaussian"><stddev>1e-4</stddev><bias_mean>2e-5</bias_mean></noise></x>
      <z><noise type="gaussian_quantized"><stddev>3e-4</stddev><precision>1e-3</precision></noise></z>
    </angular_velocity>
    <linear_acceleration>
      <y><noise type="none"><stddev>5</stddev></noise></y>
    </linear_acceleration>
  </imu>
</sensor>"#;

    #[test]
    fn parses_a_bare_block() {
        let s = parse_sdf(BLOCK, "t.sdf", None).unwrap();
        assert_eq!(s.imu.name, "imu_sensor");
        assert_eq!(s.imu.update_rate_hz, Some(200.0));
        assert_eq!(s.imu.imu.gyro[0].stddev, 1e-4);
        assert_eq!(s.imu.imu.gyro[0].bias_mean, 2e-5);
        assert_eq!(s.imu.imu.gyro[1], NoiseParams::default());
        assert_eq!(s.imu.imu.gyro[2].precision, 1e-3);
        // type none: no noise whatever the values.
        assert_eq!(s.imu.imu.accel[1], NoiseParams::default());
        assert!(s.navsat.is_none());
    }

    #[test]
    fn round_trips_through_imu_sdf_block() {
        let s = parse_sdf(BLOCK, "t.sdf", None).unwrap();
        let text = imu_sdf_block("imu_sensor", 200.0, &s.imu.imu);
        let back = parse_sdf(&text, "gen.sdf", None).unwrap();
        assert_eq!(back.imu, s.imu);
    }

    #[test]
    fn error_names_file_element_line_and_reason() {
        let bad = BLOCK.replace("<stddev>1e-4</stddev>", "<stddev>abc</stddev>");
        let e = parse_sdf(&bad, "bad.sdf", None).unwrap_err().to_string();
        assert!(e.starts_with("bad.sdf:5:"), "{e}");
        assert!(e.contains("sensor/imu/angular_velocity/x/noise/stddev"), "{e}");
        assert!(e.contains("'abc' is not a number"), "{e}");
    }
}
