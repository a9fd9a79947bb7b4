//! The parameter file: the embedded defaults (`data/teroson_ms9399.toml` for
//! the shared sections, each virtual test's own [`TestSection`] for its
//! keys), overlaid by a user file and by `--set KEY=VALUE`, then checked key
//! by key. Every error names the key and where its value came from.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use native_dem::laws::{BondLaw, BreakRule, SoftBondParams};

/// Parameters that change the particle arrangement itself (sizes, density of
/// the packing), not just the bonds: the same seed gives a different specimen.
pub const PACKING_PARAMETERS: &[&str] = &["rmin_mm", "alpha_a", "porosity"];

pub const DEFAULTS_TOML: &str = include_str!("../data/teroson_ms9399.toml");

/// Unknown sections are refused while the file is merged into the defaults,
/// before this is built: the test sections are collected by name.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Parameters {
    pub material: Material,
    pub solver: SolverConfig,
    pub packing: PackingConfig,
    pub ut: UtConfig,
    pub joint: JointConfig,
    /// Each registered test's own section ([`TestSection`]), by name; read
    /// one with [`Parameters::section`].
    /// They are merged into the defaults in rank order, and the table keeps
    /// that order (`toml`'s `preserve_order`), so they are written in it too.
    #[serde(flatten)]
    tests: toml::Table,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub sb_emod_mpa: f64,
    pub sb_kratio: f64,
    pub sb_rmul: f64,
    pub sb_ref_str_mpa: f64,
    pub beta: f64,
    pub sb_fa_deg: f64,
    pub sb_soft: f64,
    pub sb_cut: f64,
    pub sb_break: BreakRule,
    pub porosity: f64,
    pub rmin_mm: f64,
    pub alpha_a: f64,
    pub density_kg_m3: f64,
    pub contact_friction: f64,
    /// The nominal strain rate the model was calibrated at (1/s): what rate
    /// effects scale from. "auto": the parameter set's own UT.
    #[serde(default = "auto")]
    pub calibration_rate_per_s: AutoOr,
    /// The bond law, by its registered name (`native_dem::laws::bond_law`).
    #[serde(default)]
    pub bond_law: BondLaw,
    /// α of `void_growth`: the envelope is scaled by exp(−α·⟨J̄ − 1⟩).
    #[serde(default)]
    pub sb_dilatation_sensitivity: f64,
}

fn auto() -> AutoOr {
    AutoOr::Auto(AutoWord::Auto)
}

impl Material {
    pub fn soft_bond(&self) -> SoftBondParams {
        SoftBondParams {
            emod_pa: self.sb_emod_mpa * 1e6,
            kratio: self.sb_kratio,
            rmul: self.sb_rmul,
            ref_strength_pa: self.sb_ref_str_mpa * 1e6,
            beta: self.beta,
            friction_angle_rad: self.sb_fa_deg.to_radians(),
            softening_factor: self.sb_soft,
            cut: self.sb_cut,
            // The paper's law: no TOML key; the effects library sets these on a scene's bond materials.
            compression_ratio: SoftBondParams::PAPER_COMPRESSION_RATIO,
            tension_stiffening: SoftBondParams::PAPER_TENSION_STIFFENING,
            break_rule: self.sb_break,
            law: self.bond_law,
            dilatation_sensitivity: self.sb_dilatation_sensitivity,
        }
    }
}

/// "auto" or a number.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum AutoOr {
    Value(f64),
    Auto(AutoWord),
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    Auto,
}

impl AutoOr {
    pub fn value(self) -> Option<f64> {
        match self {
            AutoOr::Value(v) => Some(v),
            AutoOr::Auto(_) => None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    pub local_damping: f64,
    pub bond_damping_ratio: f64,
    pub timestep_safety: f64,
    pub timestep_s: AutoOr,
    pub density_scale: AutoOr,
    pub quasi_static_mach: f64,
    pub skin_fraction: f64,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PackingKind {
    Random,
    Hexagonal,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingConfig {
    pub kind: PackingKind,
    pub bond_gap_fraction: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UtConfig {
    pub length_mm: f64,
    pub width_mm: f64,
    pub grip_layers: u32,
    pub grip_speed_m_s: f64,
    pub gauge_length_mm: f64,
    pub stop_fraction_of_peak: f64,
    pub max_strain: f64,
    pub sample_strain: f64,
    /// Past this grip strain the moduli and the Poisson ratio have been read,
    /// and the grips speed up, by `speed_up_to_strain`, to the loading Mach
    /// number `speed_up_to_mach` (none where the run starts at or above it).
    pub speed_up_from_strain: f64,
    pub speed_up_to_strain: f64,
    pub speed_up_to_mach: f64,
}

impl UtConfig {
    /// The nominal strain rate (1/s): grip speed over specimen length.
    pub fn nominal_strain_rate(&self) -> f64 {
        self.grip_speed_m_s / (self.length_mm * 1e-3)
    }
}

impl Parameters {
    /// The rate the model was calibrated at made explicit: "auto" becomes
    /// this set's own UT rate. Done before a test's own rate is set, so that
    /// the reference stays the model's and does not follow the test.
    pub fn with_calibration_rate_fixed(mut self) -> Parameters {
        if self.material.calibration_rate_per_s.value().is_none() {
            self.material.calibration_rate_per_s = AutoOr::Value(self.ut.nominal_strain_rate());
        }
        self
    }

    /// The test section `name`, typed. Every section was parsed and checked
    /// when the parameters were loaded, so failing here is a bug in the test
    /// that names the section, not bad input.
    pub fn section<T: serde::de::DeserializeOwned>(&self, name: &str) -> T {
        let table = self.tests.get(name).cloned().unwrap_or_else(|| panic!("no test section [{name}] is registered"));
        table.try_into().unwrap_or_else(|e| panic!("[{name}] no longer parses as its test reads it: {e}"))
    }

    /// Replaces the test section `name` (a test's own code changing its geometry).
    pub fn set_section<T: Serialize>(&mut self, name: &str, section: &T) {
        let value = toml::Value::try_from(section).expect("a test section serialises to TOML");
        self.tests.insert(name.into(), value);
    }
}

/// A virtual test's own section of the parameter file: its keys, their
/// defaults and their checks live in the test's file, which registers it
/// with [`register_test_section!`]. The loader merges every registered section
/// into the defaults, so `--set`, parameter files, campaigns and error
/// messages treat it as they treat the shared sections.
pub struct TestSection {
    pub name: &'static str,
    /// Sections are written in this order, after the shared ones.
    pub rank: u32,
    /// The section's keys and defaults: the body of a TOML table, comments allowed.
    pub defaults_toml: &'static str,
    /// Checks the section of a loaded set ([`typed_section`], then [`Check`] rules).
    pub check: fn(&Loaded) -> Result<(), ConfigError>,
}

inventory::collect!(TestSection);

/// The registered test sections, in their rank order.
pub fn test_sections() -> Vec<&'static TestSection> {
    let mut sections: Vec<&'static TestSection> = inventory::iter::<TestSection>.into_iter().collect();
    sections.sort_by_key(|s| (s.rank, s.name));
    sections
}

/// The embedded shared defaults with every test section's defaults after them.
fn default_table() -> &'static toml::Table {
    static TABLE: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut table: toml::Table = toml::from_str(DEFAULTS_TOML).expect("the embedded defaults parse");
        for section in test_sections() {
            let body: toml::Table = toml::from_str(section.defaults_toml)
                .unwrap_or_else(|e| panic!("the defaults of test section [{}] parse: {e}", section.name));
            assert!(
                table.insert(section.name.into(), body.into()).is_none(),
                "section [{}] is registered twice",
                section.name
            );
        }
        table
    })
}

/// The test section `name` of a loaded set, typed, with a wrong value named
/// by its key and origin as the shared sections' are.
pub fn typed_section<T: serde::de::DeserializeOwned>(loaded: &Loaded, name: &str) -> Result<T, ConfigError> {
    let table = loaded.parameters.tests.get(name).cloned().unwrap_or(toml::Value::Table(Default::default()));
    table.try_into().map_err(|e: toml::de::Error| {
        let field = e.to_string().split('`').nth(1).unwrap_or("?").to_string();
        let key = if field.contains('.') { field } else { format!("{name}.{field}") };
        ConfigError::BadValue { origin: loaded.origin(&key), key, message: e.message().to_string() }
    })
}

/// What a virtual test's own section is: its typed keys, where it sits, its
/// defaults and its range rules. [`register_test_section!`] hands it to the loader.
pub trait SectionConfig: Serialize + serde::de::DeserializeOwned {
    /// The section's name in the parameter file, `[NAME]`.
    const NAME: &'static str;
    /// Sections are written in this order, after the shared ones.
    const RANK: u32;
    /// The section's keys and defaults: the body of a TOML table, comments allowed.
    const DEFAULTS_TOML: &'static str;
    /// The range rules of a parsed section; keys are named `NAME.key`.
    fn check(&self, rules: &Check) -> Result<(), ConfigError>;

    /// The section of a loaded parameter set.
    fn of(parameters: &Parameters) -> Self {
        parameters.section(Self::NAME)
    }
}

/// Parses and checks section `T` of a loaded set: what [`TestSection::check`] runs.
pub fn check_section<T: SectionConfig>(loaded: &Loaded) -> Result<(), ConfigError> {
    typed_section::<T>(loaded, T::NAME)?.check(&Check::new(loaded))
}

#[doc(hidden)]
pub use inventory;

/// Registers a [`SectionConfig`] with the loader, from the test's own file.
#[macro_export]
macro_rules! register_test_section {
    ($section:ty) => {
        $crate::config::inventory::submit! {
            $crate::config::TestSection {
                name: <$section as $crate::config::SectionConfig>::NAME,
                rank: <$section as $crate::config::SectionConfig>::RANK,
                defaults_toml: <$section as $crate::config::SectionConfig>::DEFAULTS_TOML,
                check: $crate::config::check_section::<$section>,
            }
        }
    };
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    pub adherend: String,
    pub adherend_top: String,
    pub adhesive_thickness_mm: f64,
    pub bond_length_mm: f64,
    pub load_speed_m_s: f64,
    pub min_layers: u32,
    pub fracture_threshold: f64,
    pub max_separation_mm: f64,
    pub sample_separation_mm: f64,
    /// Overrides the Young's modulus of both adherends (the thickness study's 10/70/200 GPa).
    pub adherend_modulus_gpa: AutoOr,
}

impl JointConfig {
    /// The adherend materials (bottom, top).
    pub fn adherend_names(&self) -> (&str, &str) {
        let top = if self.adherend_top.is_empty() { &self.adherend } else { &self.adherend_top };
        (&self.adherend, top)
    }
}

impl crate::adherend::AdherendOverrides for JointConfig {
    fn modulus_override_gpa(&self) -> Option<f64> {
        self.adherend_modulus_gpa.value()
    }
}

/// Where a key's value came from, for error messages.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    Default,
    File { path: PathBuf, line: usize },
    Override(String),
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Origin::Default => write!(f, "the built-in defaults"),
            Origin::File { path, line } => write!(f, "{}:{}", path.display(), line),
            Origin::Override(arg) => write!(f, "--set {arg}"),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read parameter file {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("malformed TOML in {path}: {message}")]
    Syntax { path: PathBuf, message: String },
    #[error("unknown key `{key}` at {origin}; known keys in [{section}]: {known}")]
    UnknownKey { key: String, origin: Origin, section: String, known: String },
    #[error("bad --set argument `{0}`: expected KEY=VALUE, e.g. --set sb_emod_mpa=2.0")]
    BadOverride(String),
    #[error("key `{key}` at {origin}: {message}")]
    BadValue { key: String, origin: Origin, message: String },
    #[error("parameter `{key}` = {value} at {origin} is out of range: {rule}")]
    OutOfRange { key: String, value: String, origin: Origin, rule: String },
}

/// A parameter set with the provenance of each key.
pub struct Loaded {
    pub parameters: Parameters,
    pub origins: BTreeMap<String, Origin>,
}

impl Loaded {
    pub fn origin(&self, key: &str) -> Origin {
        self.origins.get(key).cloned().unwrap_or(Origin::Default)
    }
}

pub fn defaults() -> Parameters {
    toml::Value::Table(default_table().clone()).try_into().expect("the embedded defaults parse")
}

/// Defaults, then `file`, then each `--set` override, in that order.
pub fn load(file: Option<&Path>, overrides: &[String]) -> Result<Loaded, ConfigError> {
    let text = match file {
        Some(path) => {
            Some(std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: path.into(), source })?)
        }
        None => None,
    };
    load_text(file.zip(text.as_deref()), overrides)
}

/// `parameters` with `overrides` on top, checked as [`load`] checks a file.
pub fn apply(parameters: &Parameters, overrides: &[String]) -> Result<Parameters, ConfigError> {
    let text = toml::to_string(parameters).expect("parameters serialise");
    Ok(load_text(Some((Path::new("<parameters>"), &text)), overrides)?.parameters)
}

fn load_text(file: Option<(&Path, &str)>, overrides: &[String]) -> Result<Loaded, ConfigError> {
    let mut table: toml::Table = default_table().clone();
    let mut origins = BTreeMap::new();
    if let Some((path, text)) = file {
        let text = text.to_string();
        let user: toml::Table = toml::from_str(&text)
            .map_err(|e| ConfigError::Syntax { path: path.into(), message: e.to_string().trim_end().to_string() })?;
        for (section, value) in user {
            let section_origin = Origin::File { path: path.into(), line: line_of(&text, None, &section) };
            let toml::Value::Table(entries) = value else {
                return Err(ConfigError::UnknownKey {
                    key: section,
                    origin: section_origin,
                    section: "top level".into(),
                    known: format!("sections {}", known_keys(&table)),
                });
            };
            if !table.contains_key(&section) {
                return Err(ConfigError::UnknownKey {
                    key: section,
                    origin: section_origin,
                    section: "top level".into(),
                    known: format!("sections {}", known_keys(&table)),
                });
            }
            for (key, v) in entries {
                let origin = Origin::File { path: path.into(), line: line_of(&text, Some(&section), &key) };
                let full = set_key(&mut table, Some(&section), &key, v, &origin)?;
                origins.insert(full, origin);
            }
        }
    }
    for arg in overrides {
        let (key, raw) = arg.split_once('=').ok_or_else(|| ConfigError::BadOverride(arg.clone()))?;
        let key = key.trim();
        let raw = raw.trim();
        let value = parse_override_value(raw);
        let origin = Origin::Override(arg.clone());
        let (section, key) = match key.split_once('.') {
            Some((s, k)) => (Some(s.to_string()), k.to_string()),
            None => (section_of(&table, key), key.to_string()),
        };
        let full = set_key(&mut table, section.as_deref(), &key, value, &origin)?;
        origins.insert(full, origin);
    }
    let parameters: Parameters = toml::Value::Table(table.clone()).try_into().map_err(|e: toml::de::Error| {
        let message = e.message().to_string();
        let quoted = e.to_string().split('`').nth(1).unwrap_or("?").to_string();
        // serde names the key for a wrong type but only the value for an
        // unknown enum word: then the key is the one the user gave that word.
        let key = if origins.contains_key(&quoted) {
            quoted
        } else {
            origins
                .keys()
                .find(|k| value_at(&table, k).and_then(|v| v.as_str().map(|w| w == quoted)).unwrap_or(false))
                .cloned()
                .unwrap_or(quoted)
        };
        ConfigError::BadValue { origin: origins.get(&key).cloned().unwrap_or(Origin::Default), key, message }
    })?;
    let loaded = Loaded { parameters, origins };
    validate(&loaded)?;
    Ok(loaded)
}

/// The value at a dotted key (`section.key`) of the merged table.
fn value_at<'a>(table: &'a toml::value::Table, dotted: &str) -> Option<&'a toml::Value> {
    let (section, key) = dotted.split_once('.')?;
    table.get(section)?.as_table()?.get(key)
}

/// A bare word such as `one_minus_gamma` is taken as a string.
fn parse_override_value(raw: &str) -> toml::Value {
    let doc = format!("v = {raw}");
    match toml::from_str::<toml::Table>(&doc) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    }
}

fn section_of(table: &toml::Table, key: &str) -> Option<String> {
    table.iter().find_map(|(s, v)| v.as_table().filter(|t| t.contains_key(key)).map(|_| s.clone()))
}

fn known_keys(table: &toml::Table) -> String {
    table.keys().cloned().collect::<Vec<_>>().join(", ")
}

fn set_key(
    table: &mut toml::Table,
    section: Option<&str>,
    key: &str,
    value: toml::Value,
    origin: &Origin,
) -> Result<String, ConfigError> {
    let sections = known_keys(table);
    let Some(section) = section else {
        let all: Vec<String> = table
            .iter()
            .flat_map(|(s, v)| v.as_table().into_iter().flat_map(move |t| t.keys().map(move |k| format!("{s}.{k}"))))
            .collect();
        return Err(ConfigError::UnknownKey {
            key: key.into(),
            origin: origin.clone(),
            section: "any section".into(),
            known: all.join(", "),
        });
    };
    let Some(toml::Value::Table(entries)) = table.get_mut(section) else {
        return Err(ConfigError::UnknownKey {
            key: section.into(),
            origin: origin.clone(),
            section: "top level".into(),
            known: sections,
        });
    };
    let Some(slot) = entries.get_mut(key) else {
        let known = entries.keys().cloned().collect::<Vec<_>>().join(", ");
        return Err(ConfigError::UnknownKey {
            key: format!("{section}.{key}"),
            origin: origin.clone(),
            section: section.into(),
            known,
        });
    };
    // TOML writes 2 for 2.0; a float key given an integer is still a number.
    *slot = match (&*slot, value) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (_, v) => v,
    };
    Ok(format!("{section}.{key}"))
}

/// 1-based line of `key = ...` inside `[section]` of a TOML text (best effort).
fn line_of(text: &str, section: Option<&str>, key: &str) -> usize {
    let mut current: Option<String> = None;
    for (n, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(name) = t.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            current = Some(name.trim().to_string());
            if section.is_none() && name.trim() == key {
                return n + 1;
            }
            continue;
        }
        let in_section = match section {
            Some(s) => current.as_deref() == Some(s),
            None => current.is_none(),
        };
        if in_section && t.split('=').next().map(str::trim) == Some(key) {
            return n + 1;
        }
    }
    0
}

/// The range rules of a section, each error naming the key and its origin.
pub struct Check<'a> {
    loaded: &'a Loaded,
}

impl<'a> Check<'a> {
    pub fn new(loaded: &'a Loaded) -> Check<'a> {
        Check { loaded }
    }
    pub fn rule(&self, key: &str, value: f64, ok: bool, rule: &str) -> Result<(), ConfigError> {
        if ok && value.is_finite() {
            Ok(())
        } else {
            Err(ConfigError::OutOfRange {
                key: key.into(),
                value: value.to_string(),
                origin: self.loaded.origin(key),
                rule: rule.into(),
            })
        }
    }
    pub fn positive(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        self.rule(key, v, v > 0.0, "must be > 0")
    }
    pub fn within(&self, key: &str, v: f64, lo: f64, hi: f64, rule: &str) -> Result<(), ConfigError> {
        self.rule(key, v, v >= lo && v <= hi, rule)
    }
}

pub fn validate(loaded: &Loaded) -> Result<(), ConfigError> {
    let c = Check { loaded };
    let m = &loaded.parameters.material;
    c.positive("material.sb_emod_mpa", m.sb_emod_mpa)?;
    c.positive("material.sb_kratio", m.sb_kratio)?;
    c.positive("material.sb_rmul", m.sb_rmul)?;
    c.positive("material.sb_ref_str_mpa", m.sb_ref_str_mpa)?;
    c.positive("material.beta", m.beta)?;
    c.rule("material.sb_fa_deg", m.sb_fa_deg, (0.0..90.0).contains(&m.sb_fa_deg), "must be in [0, 90) degrees")?;
    c.rule("material.sb_soft", m.sb_soft, m.sb_soft >= 0.0, "must be ≥ 0 (0 is brittle)")?;
    c.within("material.sb_cut", m.sb_cut, 0.0, 1.0, "must be in [0, 1]")?;
    c.rule("material.porosity", m.porosity, (0.0..1.0).contains(&m.porosity), "must be in [0, 1)")?;
    c.positive("material.rmin_mm", m.rmin_mm)?;
    c.rule("material.alpha_a", m.alpha_a, m.alpha_a >= 1.0, "must be ≥ 1 (it is rmax/rmin)")?;
    c.positive("material.density_kg_m3", m.density_kg_m3)?;
    c.rule("material.contact_friction", m.contact_friction, m.contact_friction >= 0.0, "must be ≥ 0")?;
    c.rule(
        "material.sb_dilatation_sensitivity",
        m.sb_dilatation_sensitivity,
        m.sb_dilatation_sensitivity >= 0.0 && (m.sb_dilatation_sensitivity == 0.0 || m.bond_law.needs_dilatation()),
        &format!(
            "must be ≥ 0, and is read only by bond_law = \"{}\" (this file has \"{}\")",
            BondLaw::VoidGrowth.name(),
            m.bond_law.name()
        ),
    )?;
    if let Some(rate) = m.calibration_rate_per_s.value() {
        c.rule("material.calibration_rate_per_s", rate, rate > 0.0 && rate.is_finite(), "must be > 0 (or \"auto\")")?;
    }
    let s = &loaded.parameters.solver;
    c.rule("solver.local_damping", s.local_damping, (0.0..1.0).contains(&s.local_damping), "must be in [0, 1)")?;
    c.rule("solver.bond_damping_ratio", s.bond_damping_ratio, s.bond_damping_ratio >= 0.0, "must be ≥ 0")?;
    c.rule(
        "solver.timestep_safety",
        s.timestep_safety,
        s.timestep_safety > 0.0 && s.timestep_safety <= 1.0,
        "must be in (0, 1]",
    )?;
    if let Some(dt) = s.timestep_s.value() {
        c.positive("solver.timestep_s", dt)?;
    }
    if let Some(scale) = s.density_scale.value() {
        c.rule("solver.density_scale", scale, scale >= 1.0, "must be ≥ 1 (or \"auto\")")?;
    }
    c.positive("solver.quasi_static_mach", s.quasi_static_mach)?;
    c.positive("solver.skin_fraction", s.skin_fraction)?;
    let p = &loaded.parameters.packing;
    c.rule("packing.bond_gap_fraction", p.bond_gap_fraction, p.bond_gap_fraction >= 0.0, "must be ≥ 0")?;
    let u = &loaded.parameters.ut;
    c.positive("ut.length_mm", u.length_mm)?;
    c.positive("ut.width_mm", u.width_mm)?;
    c.rule("ut.grip_layers", u.grip_layers as f64, u.grip_layers >= 1, "must be ≥ 1")?;
    c.positive("ut.grip_speed_m_s", u.grip_speed_m_s)?;
    c.rule(
        "ut.gauge_length_mm",
        u.gauge_length_mm,
        u.gauge_length_mm > 0.0 && u.gauge_length_mm < u.length_mm,
        "must be > 0 and shorter than ut.length_mm",
    )?;
    c.within("ut.stop_fraction_of_peak", u.stop_fraction_of_peak, 0.0, 1.0, "must be in [0, 1]")?;
    c.positive("ut.max_strain", u.max_strain)?;
    c.positive("ut.sample_strain", u.sample_strain)?;
    c.rule("ut.speed_up_from_strain", u.speed_up_from_strain, u.speed_up_from_strain >= 0.0, "must be ≥ 0")?;
    c.rule(
        "ut.speed_up_to_strain",
        u.speed_up_to_strain,
        u.speed_up_to_strain > u.speed_up_from_strain,
        "must be greater than ut.speed_up_from_strain",
    )?;
    c.within("ut.speed_up_to_mach", u.speed_up_to_mach, 0.0, 0.5, "must be in [0, 0.5] (0: constant speed)")?;
    let j = &loaded.parameters.joint;
    for (key, name) in [("joint.adherend", &j.adherend), ("joint.adherend_top", &j.adherend_top)] {
        if !(name.is_empty() && key == "joint.adherend_top") {
            if let Err(e) = crate::adherend::material(name) {
                return Err(ConfigError::OutOfRange {
                    key: key.into(),
                    value: format!("\"{name}\""),
                    origin: loaded.origin(key),
                    rule: e.to_string(),
                });
            }
        }
    }
    c.positive("joint.adhesive_thickness_mm", j.adhesive_thickness_mm)?;
    c.positive("joint.bond_length_mm", j.bond_length_mm)?;
    c.positive("joint.load_speed_m_s", j.load_speed_m_s)?;
    c.rule("joint.min_layers", j.min_layers as f64, j.min_layers >= 1, "must be ≥ 1")?;
    c.rule(
        "joint.fracture_threshold",
        j.fracture_threshold,
        j.fracture_threshold > 0.0 && j.fracture_threshold < 1.0,
        "must be in (0, 1)",
    )?;
    c.positive("joint.max_separation_mm", j.max_separation_mm)?;
    c.positive("joint.sample_separation_mm", j.sample_separation_mm)?;
    if let Some(e) = j.adherend_modulus_gpa.value() {
        c.positive("joint.adherend_modulus_gpa", e)?;
    }
    let rmax = m.rmin_mm * m.alpha_a;
    c.rule(
        "material.rmin_mm",
        m.rmin_mm,
        u.width_mm >= 10.0 * rmax,
        &format!("rmin·alpha_a = {rmax} mm leaves fewer than 5 particles across the {} mm specimen", u.width_mm),
    )?;
    for section in test_sections() {
        (section.check)(loaded)?;
    }
    Ok(())
}

/// The numeric value of a bare parameter key (as `--set` takes it), from any section.
pub fn numeric_value(parameters: &Parameters, key: &str) -> Option<f64> {
    let table = toml::Table::try_from(parameters).ok()?;
    table.values().filter_map(|v| v.as_table()).find_map(|section| match section.get(key)? {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    })
}

/// The section of the parameter file that holds a bare key.
pub fn section_of_key(key: &str) -> Option<String> {
    section_of(default_table(), key)
}
