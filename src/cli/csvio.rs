//! CSV output (a header and numeric or text cells) and the IMU-record CSV
//! input of `allan --csv`.
//!
//! ## IMU record format (input)
//!
//! ```text
//! t,gx,gy,gz,ax,ay,az
//! 0.000,1.2e-5,-3.0e-6,7.1e-5,0.012,-0.003,-9.806
//! ...
//! ```
//!
//! Time in seconds (strictly increasing), angular rate in rad/s, specific
//! force in m/s^2, body axes. The header is required (column names are
//! matched case-insensitively, in this order). Blank lines and lines starting
//! with `#` are skipped. Any bad line is an error naming the file and line:
//! wrong column count, a cell that is not a number, NaN or infinity, or a
//! time that does not increase.

use std::io::{BufRead, BufWriter, Write};
use std::path::Path;

use super::common::CliError;

/// One CSV cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Num(f64),
    Text(String),
}

impl From<f64> for Cell {
    fn from(x: f64) -> Self {
        Cell::Num(x)
    }
}
impl From<&str> for Cell {
    fn from(s: &str) -> Self {
        Cell::Text(s.into())
    }
}
impl From<String> for Cell {
    fn from(s: String) -> Self {
        Cell::Text(s)
    }
}
impl From<u64> for Cell {
    fn from(x: u64) -> Self {
        Cell::Text(x.to_string())
    }
}

fn cell_text(c: &Cell) -> String {
    match c {
        // Shortest representation that round-trips; empty for NaN.
        Cell::Num(x) if x.is_finite() => format!("{x}"),
        Cell::Num(_) => String::new(),
        Cell::Text(s) if s.contains([',', '"', '\n']) => format!("\"{}\"", s.replace('"', "\"\"")),
        Cell::Text(s) => s.clone(),
    }
}

/// Write a CSV file: header, then rows. Non-finite numbers are written as
/// empty cells.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<Cell>]) -> Result<(), CliError> {
    let f = std::fs::File::create(path).map_err(|e| CliError::io(path, e))?;
    let mut w = BufWriter::new(f);
    let io = |e| CliError::io(path, e);
    writeln!(w, "{}", header.join(",")).map_err(io)?;
    for r in rows {
        let line: Vec<String> = r.iter().map(cell_text).collect();
        writeln!(w, "{}", line.join(",")).map_err(io)?;
    }
    w.flush().map_err(io)?;
    Ok(())
}

/// An IMU record in memory: columns of equal length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImuRecord {
    /// Sample times [s].
    pub t_s: Vec<f64>,
    /// Angular rate per axis x, y, z [rad/s].
    pub gyro: [Vec<f64>; 3],
    /// Specific force per axis x, y, z [m/s^2].
    pub accel: [Vec<f64>; 3],
}

impl ImuRecord {
    pub fn len(&self) -> usize {
        self.t_s.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
    /// Mean sample rate over the record, (n-1) / (t_last - t_first) [Hz].
    pub fn mean_rate_hz(&self) -> Option<f64> {
        let n = self.t_s.len();
        if n < 2 {
            return None;
        }
        let span = self.t_s[n - 1] - self.t_s[0];
        (span > 0.0).then(|| (n - 1) as f64 / span)
    }
}

pub const IMU_COLUMNS: [&str; 7] = ["t", "gx", "gy", "gz", "ax", "ay", "az"];

/// Timing of a record: mean rate and how irregular the intervals are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    pub rate_hz: f64,
    /// Largest |dt - mean dt| / mean dt.
    pub max_rel_jitter: f64,
    /// Intervals longer than 1.5 mean dt (dropped samples).
    pub gaps: usize,
}

/// Read an IMU record CSV (format in the module documentation).
pub fn read_imu_csv(path: &Path) -> Result<(ImuRecord, Timing), CliError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| CliError::InputFile { file: file.clone(), reason: format!("cannot open: {e}") })?;
    let reader = std::io::BufReader::new(f);
    let mut rec = ImuRecord::default();
    let mut header_seen = false;
    let mut prev_t: Option<(f64, usize)> = None;
    for (i, line) in reader.lines().enumerate() {
        let lineno = i + 1;
        let line = line.map_err(|e| CliError::Input { file: file.clone(), line: lineno, reason: format!("cannot read: {e}") })?;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        let bad = |reason: String| CliError::Input { file: file.clone(), line: lineno, reason };
        if !header_seen {
            let names: Vec<String> = cells.iter().map(|c| c.to_ascii_lowercase()).collect();
            if names != IMU_COLUMNS {
                return Err(bad(format!("expected the header '{}', got '{trimmed}'", IMU_COLUMNS.join(","))));
            }
            header_seen = true;
            continue;
        }
        if cells.len() != IMU_COLUMNS.len() {
            return Err(bad(format!("expected {} columns ({}), got {}", IMU_COLUMNS.len(), IMU_COLUMNS.join(","), cells.len())));
        }
        let mut v = [0.0f64; 7];
        for (k, (c, name)) in cells.iter().zip(IMU_COLUMNS).enumerate() {
            let x: f64 = c.parse().map_err(|_| bad(format!("column '{name}': '{c}' is not a number")))?;
            if !x.is_finite() {
                return Err(bad(format!("column '{name}': {c} is not finite")));
            }
            v[k] = x;
        }
        if let Some((pt, pl)) = prev_t {
            if v[0] <= pt {
                return Err(bad(format!("time {} s is not after the previous sample's {} s (line {pl})", v[0], pt)));
            }
        }
        prev_t = Some((v[0], lineno));
        rec.t_s.push(v[0]);
        for k in 0..3 {
            rec.gyro[k].push(v[1 + k]);
            rec.accel[k].push(v[4 + k]);
        }
    }
    if !header_seen {
        return Err(CliError::InputFile { file, reason: format!("empty: expected the header '{}' and samples", IMU_COLUMNS.join(",")) });
    }
    let Some(rate_hz) = rec.mean_rate_hz() else {
        return Err(CliError::InputFile { file, reason: format!("{} sample(s): need at least 2", rec.len()) });
    };
    let mean_dt = 1.0 / rate_hz;
    let mut max_rel_jitter: f64 = 0.0;
    let mut gaps = 0;
    for w in rec.t_s.windows(2) {
        let dt = w[1] - w[0];
        max_rel_jitter = max_rel_jitter.max((dt - mean_dt).abs() / mean_dt);
        if dt > 1.5 * mean_dt {
            gaps += 1;
        }
    }
    Ok((rec, Timing { rate_hz, max_rel_jitter, gaps }))
}

/// Write an IMU record in the input format (for tests and for saving a
/// generated record).
pub fn write_imu_csv(path: &Path, rec: &ImuRecord) -> Result<(), CliError> {
    let f = std::fs::File::create(path).map_err(|e| CliError::io(path, e))?;
    let mut w = BufWriter::new(f);
    let io = |e| CliError::io(path, e);
    writeln!(w, "{}", IMU_COLUMNS.join(",")).map_err(io)?;
    for i in 0..rec.len() {
        writeln!(
            w,
            "{},{},{},{},{},{},{}",
            rec.t_s[i], rec.gyro[0][i], rec.gyro[1][i], rec.gyro[2][i], rec.accel[0][i], rec.accel[1][i], rec.accel[2][i]
        )
        .map_err(io)?;
    }
    w.flush().map_err(io)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A directory removed when dropped (also when the test fails).
    struct Scratch(std::path::PathBuf);
    impl Scratch {
        fn new(name: &str) -> Scratch {
            let d = std::env::temp_dir().join(format!("ins_gps_sim_csv_{name}_{}", std::process::id()));
            std::fs::create_dir_all(&d).unwrap();
            Scratch(d)
        }
        fn file(&self, name: &str, text: &str) -> std::path::PathBuf {
            let p = self.0.join(name);
            std::fs::write(&p, text).unwrap();
            p
        }
    }
    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn reads_and_rejects_with_line_numbers() {
        let dir = Scratch::new("read");
        let tmp = |name: &str, text: &str| dir.file(name, text);
        let p = tmp("ok.csv", "# comment\nt,gx,gy,gz,ax,ay,az\n0,1,2,3,4,5,6\n\n0.01,1,2,3,4,5,6\n0.02,1,2,3,4,5,6\n");
        let (r, t) = read_imu_csv(&p).unwrap();
        assert_eq!(r.len(), 3);
        assert!((t.rate_hz - 100.0).abs() < 1e-9);
        assert_eq!(r.accel[2], vec![6.0; 3]);

        let cases = [
            ("cols.csv", "t,gx,gy,gz,ax,ay,az\n0,1,2,3,4,5,6\n0.01,1,2,3,4,5\n", ":3: expected 7 columns"),
            ("nan.csv", "t,gx,gy,gz,ax,ay,az\n0,1,NaN,3,4,5,6\n", ":2: column 'gy': NaN is not finite"),
            ("num.csv", "t,gx,gy,gz,ax,ay,az\n0,1,2,x,4,5,6\n", ":2: column 'gz': 'x' is not a number"),
            ("mono.csv", "t,gx,gy,gz,ax,ay,az\n0,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n", ":4: time 0.01 s is not after"),
            ("hdr.csv", "time,gx,gy,gz,ax,ay,az\n", ":1: expected the header"),
        ];
        for (name, text, want) in cases {
            let p = tmp(name, text);
            let e = read_imu_csv(&p).unwrap_err().to_string();
            assert!(e.contains(&format!("{}{want}", p.display())), "{name}: {e}");
        }
    }

    #[test]
    fn round_trip() {
        let rec = ImuRecord {
            t_s: vec![0.0, 0.004, 0.008],
            gyro: [vec![1e-5, 2e-5, -3e-5], vec![0.1, 0.2, 0.3], vec![0.0; 3]],
            accel: [vec![0.01; 3], vec![-0.02; 3], vec![-9.80665; 3]],
        };
        let dir = Scratch::new("rt");
        let p = dir.0.join("rt.csv");
        write_imu_csv(&p, &rec).unwrap();
        assert_eq!(read_imu_csv(&p).unwrap().0, rec);
    }
}
