//! Experiment data: a directory of measured curves with a `manifest.toml`
//! (docs/experiments.md). Loading checks everything a diagnosis needs and
//! names the file, line and column of anything wrong; nothing here knows an
//! engine.
//!
//! ```toml
//! description = "Teroson MS 9399, lab series 2026-03"
//!
//! [tests.ut]
//! test = "ut"                      # the virtual test that reproduces it
//! role = "calibration"             # or "validation", "held_out"
//! loading_rate_m_s = 0.1           # grip or cross-head speed
//! adherends = []                   # joints: [bottom, top] from data/adherends.toml
//! geometry = { length_mm = 20.0, width_mm = 5.0 }   # keys of the test's config section
//! specimens = ["ut_1.csv", "ut_2.csv", "ut_3.csv"]
//! ```
//!
//! Each specimen CSV has a header row with units: one abscissa
//! (`strain`, `strain_percent`, or a displacement-like `*_mm`/`*_m` column:
//! displacement, opening, deflection, separation), one ordinate (`stress_mpa`,
//! `stress_pa`, `traction_mpa`, `load_n`, `load_kn`, `load_n_per_mm`), and
//! optionally `time_s`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod curve;
pub mod specimen;

pub use curve::{Curve, Quantity, RawCurve};

pub const MANIFEST: &str = "manifest.toml";

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Fits the base model; its residual gaps count in the diagnosis.
    Calibration,
    /// Never fits the base model: where the diagnosis looks for gaps and
    /// chooses and fits the effect that explains them.
    Validation,
    /// Enters nothing before the diagnosis's verdict is fixed: the
    /// independent check of that verdict.
    HeldOut,
}

impl Role {
    /// Whether the diagnosis may look at the test before its verdict.
    pub fn seen_before_verdict(self) -> bool {
        self != Role::HeldOut
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Role::Calibration => "calibration",
            Role::Validation => "validation",
            Role::HeldOut => "held_out",
        })
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestEntry {
    pub test: String,
    pub role: Role,
    pub loading_rate_m_s: f64,
    #[serde(default)]
    pub adherends: Vec<String>,
    #[serde(default)]
    pub geometry: BTreeMap<String, f64>,
    /// The specimen's dimensions (`[tests.NAME.specimen]`, keys in [`specimen::keys`]).
    #[serde(default)]
    pub specimen: BTreeMap<String, f64>,
    /// "monotonic" (the default): the abscissa may not go back; "cyclic" allows unloading.
    #[serde(default)]
    pub loading: Loading,
    pub specimens: Vec<PathBuf>,
}

impl TestEntry {
    /// The `--set` overrides this test makes to a model: rate, adherends, geometry.
    pub fn model_overrides(&self) -> Vec<String> {
        let mut o = vec![if self.test == "ut" {
            format!("ut.grip_speed_m_s={}", self.loading_rate_m_s)
        } else {
            format!("joint.load_speed_m_s={}", self.loading_rate_m_s)
        }];
        if let Some(bottom) = self.adherends.first() {
            o.push(format!("joint.adherend=\"{bottom}\""));
            o.push(format!("joint.adherend_top=\"{}\"", self.adherends.get(1).cloned().unwrap_or_default()));
        }
        o.extend(self.geometry.iter().map(|(k, v)| format!("{k}={v}")));
        o
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Loading {
    #[default]
    Monotonic,
    Cyclic,
}

/// A monotonic curve may step back by this fraction of its abscissa range
/// (extensometer jitter) without being called non-monotonic.
pub const MONOTONIC_TOLERANCE: f64 = 1e-3;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    #[serde(default)]
    pub description: String,
    pub tests: BTreeMap<String, TestEntry>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ExperimentTest {
    pub name: String,
    /// The manifest line of its `[tests.NAME]` table, for messages.
    pub line: usize,
    /// The line of its `[tests.NAME.specimen]` table, or of `[tests.NAME]` when written inline.
    pub specimen_line: usize,
    pub entry: TestEntry,
    pub curves: Vec<Curve>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Experiments {
    pub dir: PathBuf,
    pub description: String,
    pub tests: Vec<ExperimentTest>,
}

impl Experiments {
    pub fn with_role(&self, role: Role) -> impl Iterator<Item = &ExperimentTest> {
        self.tests.iter().filter(move |t| t.entry.role == role)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("{path}: cannot read: {message}")]
    Unreadable { path: String, message: String },
    #[error("{path}: {message}")]
    Manifest { path: String, message: String },
    #[error("{path}:{line}: [tests.{test}] {message}")]
    Entry { path: String, line: usize, test: String, message: String },
    #[error("{path}:1: {message}")]
    Header { path: String, message: String },
    #[error("{path}:{line}, column `{column}`: {message}")]
    Cell { path: String, line: usize, column: String, message: String },
    #[error("{path}: {message}")]
    Curve { path: String, message: String },
}

/// Fewest points a curve must have to show its phases.
pub const MIN_POINTS: usize = 10;

const ABSCISSA_NAMES: [&str; 5] = ["strain", "displacement", "opening", "deflection", "separation"];

/// Reads and checks the experiments in `dir`: the manifest, every specimen
/// file, every header and every cell.
pub fn load(dir: &Path) -> Result<Experiments, ExperimentError> {
    let manifest_path = dir.join(MANIFEST);
    let shown = manifest_path.display().to_string();
    let text = std::fs::read_to_string(&manifest_path)
        .map_err(|e| ExperimentError::Unreadable { path: shown.clone(), message: e.to_string() })?;
    let manifest: Manifest = toml::from_str(&text)
        .map_err(|e| ExperimentError::Manifest { path: shown.clone(), message: toml_message(&text, &e) })?;
    if manifest.tests.is_empty() {
        return Err(ExperimentError::Manifest { path: shown, message: "no [tests.NAME] entries".into() });
    }
    let known = crate::virtual_tests::names();
    let mut tests = Vec::new();
    for (name, entry) in &manifest.tests {
        let line = table_line(&text, name);
        let fail = |message: String| ExperimentError::Entry { path: shown.clone(), line, test: name.clone(), message };
        if !known.contains(&entry.test.as_str()) {
            return Err(fail(format!(
                "test = \"{}\": unknown virtual test; available: {}",
                entry.test,
                known.join(", ")
            )));
        }
        if !(entry.loading_rate_m_s.is_finite() && entry.loading_rate_m_s > 0.0) {
            return Err(fail(format!("loading_rate_m_s = {} must be > 0", entry.loading_rate_m_s)));
        }
        for a in &entry.adherends {
            crate::adherend::material(a).map_err(|e| fail(format!("adherends: {e}")))?;
        }
        if entry.adherends.len() > 2 {
            return Err(fail(format!("adherends lists {} materials; a joint has two at most", entry.adherends.len())));
        }
        for (key, value) in &entry.geometry {
            if !value.is_finite() {
                return Err(fail(format!("geometry.{key} = {value} is not a finite number")));
            }
        }
        if entry.specimens.is_empty() {
            return Err(fail("specimens is empty: list at least one CSV file".into()));
        }
        // Written inline, the specimen table is on the test's own lines.
        let specimen_line = Some(table_line(&text, &format!("{name}.specimen"))).filter(|&l| l > 1).unwrap_or(line);
        let specimen_fail = |message: String| ExperimentError::Entry {
            path: shown.clone(),
            line: specimen_line,
            test: name.clone(),
            message,
        };
        specimen::check(&entry.test, &entry.specimen).map_err(specimen_fail)?;
        let mut curves = entry.specimens.iter().map(|f| load_curve(&dir.join(f))).collect::<Result<Vec<_>, _>>()?;
        if entry.loading == Loading::Monotonic {
            for c in &curves {
                check_monotonic(c, name)?;
            }
        }
        if !entry.specimen.is_empty() {
            for c in &mut curves {
                c.notes = specimen::convert(&entry.test, &entry.specimen, c).map_err(specimen_fail)?;
            }
        }
        for c in &curves {
            specimen::check_load(&entry.test, &entry.specimen, c).map_err(|e| ExperimentError::Cell {
                path: c.file.display().to_string(),
                line: c.lines.get(e.point).copied().unwrap_or(0),
                column: if e.column_is_load { c.y_column.clone() } else { c.x_column.clone() },
                message: e.message,
            })?;
        }
        let first = &curves[0];
        if let Some(other) =
            curves.iter().find(|c| c.x_quantity != first.x_quantity || c.y_quantity != first.y_quantity)
        {
            return Err(fail(format!(
                "{} measures {:?} against {:?} but {} measures {:?} against {:?}: one test's specimens must measure the same",
                first.file.display(),
                first.y_quantity,
                first.x_quantity,
                other.file.display(),
                other.y_quantity,
                other.x_quantity
            )));
        }
        tests.push(ExperimentTest { name: name.clone(), line, specimen_line, entry: entry.clone(), curves });
    }
    if let Some(other) = tests.iter().find(|t| t.entry.role != Role::Calibration) {
        if !tests.iter().any(|t| t.entry.role == Role::Calibration) {
            return Err(ExperimentError::Entry {
                path: shown.clone(),
                line: table_line(&text, &other.name),
                test: other.name.clone(),
                message: format!(
                    "has role = \"{}\", but no test has role = \"calibration\": validation and held-out tests are \
                     judged against a model fitted on calibration tests, so give at least one",
                    other.entry.role
                ),
            });
        }
    }
    Ok(Experiments { dir: dir.to_path_buf(), description: manifest.description, tests })
}

/// The line of `[tests.NAME]` in the manifest (1 if it is written another way).
fn table_line(text: &str, name: &str) -> usize {
    let wanted = [format!("[tests.{name}]"), format!("[tests.\"{name}\"]")];
    text.lines().position(|l| wanted.iter().any(|w| l.trim_start().starts_with(w.as_str()))).map_or(1, |i| i + 1)
}

/// A curve declared monotonic whose abscissa goes back fails at the line where it does.
fn check_monotonic(c: &Curve, test: &str) -> Result<(), ExperimentError> {
    let (lo, hi) = c.x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| (a.0.min(v), a.1.max(v)));
    let tolerance = MONOTONIC_TOLERANCE * (hi - lo);
    let mut reached = f64::NEG_INFINITY;
    for (k, &x) in c.x.iter().enumerate() {
        if x < reached - tolerance {
            return Err(ExperimentError::Cell {
                path: c.file.display().to_string(),
                line: c.lines.get(k).copied().unwrap_or(0),
                column: c.x_column.clone(),
                message: format!(
                    "the abscissa goes back ({x:e} after reaching {reached:e}, SI) but [tests.{test}] declares monotonic loading; set loading = \"cyclic\" in manifest.toml if the test unloads"
                ),
            });
        }
        reached = reached.max(x);
    }
    Ok(())
}

/// The TOML error with its line number, which `toml` gives as a span.
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: {}", e.message())
        }
        None => e.message().to_string(),
    }
}

/// The quantity and SI factor of a header, or `None` if it is not one we read.
fn classify(header: &str) -> Option<(Quantity, f64)> {
    let h = header.to_ascii_lowercase();
    match h.as_str() {
        "strain" => return Some((Quantity::Strain, 1.0)),
        "strain_percent" => return Some((Quantity::Strain, 0.01)),
        "stress_mpa" | "traction_mpa" => return Some((Quantity::Stress, 1e6)),
        "stress_pa" | "traction_pa" => return Some((Quantity::Stress, 1.0)),
        "load_n" | "force_n" => return Some((Quantity::Load, 1.0)),
        "load_kn" | "force_kn" => return Some((Quantity::Load, 1e3)),
        "load_n_per_mm" | "force_n_per_mm" => return Some((Quantity::LoadPerWidth, 1e3)),
        _ => {}
    }
    let (name, unit) = h.rsplit_once('_')?;
    let factor = match unit {
        "mm" => 1e-3,
        "m" => 1.0,
        "um" => 1e-6,
        _ => return None,
    };
    ABSCISSA_NAMES[1..].contains(&name).then_some((Quantity::Displacement, factor))
}

fn is_abscissa(q: Quantity) -> bool {
    matches!(q, Quantity::Strain | Quantity::Displacement)
}

/// Reads one specimen's CSV.
pub fn load_curve(path: &Path) -> Result<Curve, ExperimentError> {
    let shown = path.display().to_string();
    let unreadable =
        |e: &dyn std::fmt::Display| ExperimentError::Unreadable { path: shown.clone(), message: e.to_string() };
    let bytes = std::fs::read(path).map_err(|e| unreadable(&e))?;
    let is_blank = |line: &[u8]| line.iter().all(u8::is_ascii_whitespace) || line.first() == Some(&b'#');
    if bytes.split(|&b| b == b'\n').all(is_blank) {
        return Err(ExperimentError::Curve {
            path: shown,
            message: format!(
                "the file is empty: a specimen CSV has a header row with units (e.g. displacement_mm,load_n) and at \
                 least {MIN_POINTS} data rows"
            ),
        });
    }
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(bytes.as_slice());
    let headers: Vec<String> = reader.headers().map_err(|e| unreadable(&e))?.iter().map(str::to_string).collect();
    let header_error = |message: String| ExperimentError::Header { path: shown.clone(), message };
    let classified: Vec<Option<(Quantity, f64)>> = headers.iter().map(|h| classify(h)).collect();
    let time = headers.iter().position(|h| h.eq_ignore_ascii_case("time_s"));
    for (h, c) in headers.iter().zip(&classified) {
        if c.is_none() && !h.eq_ignore_ascii_case("time_s") {
            return Err(header_error(format!(
                "column `{h}` is not one gepdem reads: give its unit in the name (strain, strain_percent, displacement_mm, opening_mm, deflection_mm, separation_mm, stress_mpa, traction_mpa, load_n, load_kn, load_n_per_mm, time_s)"
            )));
        }
    }
    let of = |want_x: bool| -> Vec<usize> {
        (0..headers.len()).filter(|&k| classified[k].is_some_and(|(q, _)| is_abscissa(q) == want_x)).collect()
    };
    let names = |ks: &[usize]| ks.iter().map(|&k| headers[k].as_str()).collect::<Vec<_>>().join(", ");
    let abscissae = of(true);
    let quantity = |k: usize| classified[k].expect("classified").0;
    // A displacement with a strain beside it is a machine's crosshead and its extensometer.
    let (xk, extensometer) = match abscissae.as_slice() {
        [k] => (*k, None),
        [a, b] if quantity(*a) != quantity(*b) => {
            if quantity(*a) == Quantity::Displacement {
                (*a, Some(*b))
            } else {
                (*b, Some(*a))
            }
        }
        [] => {
            return Err(header_error(format!(
                "no abscissa column (strain or a displacement) among: {}",
                headers.join(", ")
            )))
        }
        several => {
            return Err(header_error(format!(
                "more than one abscissa column: {}; give one displacement and at most one extensometer strain",
                names(several)
            )))
        }
    };
    let yk = match of(false).as_slice() {
        [k] => *k,
        [] => return Err(header_error(format!("no ordinate column (stress or load) among: {}", headers.join(", ")))),
        several => return Err(header_error(format!("more than one ordinate column: {}", names(several)))),
    };
    let (xq, xf) = classified[xk].expect("classified");
    let (yq, yf) = classified[yk].expect("classified");
    let (mut x, mut y, mut t, mut e, mut lines) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for record in reader.records() {
        let record = record.map_err(|e| match e.kind() {
            csv::ErrorKind::UnequalLengths { pos, expected_len, len } => ExperimentError::Curve {
                path: format!("{shown}:{}", pos.as_ref().map_or(0, |p| p.line())),
                message: format!("{len} fields where the header has {expected_len} ({})", headers.join(",")),
            },
            _ => unreadable(&e),
        })?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        let cell = |k: usize| -> Result<f64, ExperimentError> {
            let raw = record.get(k).unwrap_or("");
            raw.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| ExperimentError::Cell {
                path: shown.clone(),
                line,
                column: headers[k].clone(),
                message: format!("`{raw}` is not a finite number"),
            })
        };
        lines.push(line);
        x.push(cell(xk)? * xf);
        y.push(cell(yk)? * yf);
        if let Some(k) = extensometer {
            e.push(cell(k)? * classified[k].expect("classified").1);
        }
        if let Some(k) = time {
            let v = cell(k)?;
            if t.last().is_some_and(|&prev| v < prev) {
                return Err(ExperimentError::Cell {
                    path: shown.clone(),
                    line,
                    column: headers[k].clone(),
                    message: format!("time goes backwards ({v} after {})", t.last().unwrap()),
                });
            }
            t.push(v);
        }
    }
    if x.len() < MIN_POINTS {
        return Err(ExperimentError::Curve {
            path: shown,
            message: format!("{} data rows; a curve needs at least {MIN_POINTS}", x.len()),
        });
    }
    Ok(Curve {
        file: path.to_path_buf(),
        x_quantity: xq,
        y_quantity: yq,
        x_column: headers[xk].clone(),
        y_column: headers[yk].clone(),
        raw: RawCurve { x_quantity: Some(xq), y_quantity: Some(yq), x: x.clone(), y: y.clone() },
        x,
        y,
        time_s: time.map(|_| t),
        extensometer_strain: extensometer.map(|_| e),
        notes: Vec::new(),
        lines,
    })
}

/// The experimental scatter band of several specimens on a common abscissa:
/// at each of `points` abscissae up to the shortest curve's end, the mean,
/// the sample standard deviation, and the least and greatest ordinate.
#[derive(Clone, Debug, Serialize)]
pub struct Band {
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub std_dev: Vec<f64>,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

pub fn band(curves: &[Curve], points: usize) -> Option<Band> {
    let end =
        curves.iter().map(|c| c.x.iter().cloned().fold(f64::NEG_INFINITY, f64::max)).fold(f64::INFINITY, f64::min);
    let start =
        curves.iter().map(|c| c.x.iter().cloned().fold(f64::INFINITY, f64::min)).fold(f64::NEG_INFINITY, f64::max);
    if curves.is_empty() || !(end > start) || points < 2 {
        return None;
    }
    let xs: Vec<f64> = (0..points).map(|k| start + (end - start) * k as f64 / (points - 1) as f64).collect();
    let mut b = Band { x: xs.clone(), mean: vec![], std_dev: vec![], min: vec![], max: vec![] };
    for &x in &xs {
        let ys: Vec<f64> = curves.iter().filter_map(|c| interpolate_first(&c.x, &c.y, x)).collect();
        let n = ys.len() as f64;
        let mean = ys.iter().sum::<f64>() / n;
        let var = if ys.len() > 1 { ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
        b.mean.push(mean);
        b.std_dev.push(var.sqrt());
        b.min.push(ys.iter().cloned().fold(f64::INFINITY, f64::min));
        b.max.push(ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
    }
    Some(b)
}

/// Ordinate where the curve first reaches abscissa `x` (curves may unload).
fn interpolate_first(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    if xs.first().is_some_and(|&x0| x <= x0) {
        return ys.first().copied();
    }
    xs.windows(2).zip(ys.windows(2)).find(|(w, _)| w[0] <= x && x <= w[1]).map(|(w, v)| {
        if w[1] > w[0] {
            v[0] + (v[1] - v[0]) * (x - w[0]) / (w[1] - w[0])
        } else {
            v[0]
        }
    })
}
