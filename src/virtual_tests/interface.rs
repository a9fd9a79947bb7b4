//! What every virtual test is and gives: the [`VirtualTest`] trait, the
//! context a run gets, and the outcome (curve, properties, quasi-static
//! check) it returns. The registry that names the tests is in the parent
//! module, so a test never reaches up into the list that holds it.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::config::Parameters;
use crate::effects::{EffectSet, EffectSite};
use crate::engine::{Engine, EngineError, Frame, RunSummary};
use crate::scene::Scene;
use crate::timestep::Stepping;

/// Columns of a measured curve; headers carry their unit.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Curve {
    pub headers: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Curve {
    pub fn column(&self, header: &str) -> Option<Vec<f64>> {
        let k = self.headers.iter().position(|h| h == header)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
}

/// Kinetic over strain energy, sampled once the grips are at speed (ε > 0.05):
/// a run is quasi-static when it stays small.
#[derive(Clone, Debug, Default, Serialize)]
pub struct QuasiStatic {
    pub max_kinetic_to_strain_energy_pre_peak: f64,
    pub mean_kinetic_to_strain_energy: f64,
    pub mass_scale: f64,
    pub loading_mach: f64,
}

impl QuasiStatic {
    /// The check on a curve with `kinetic_energy_j` and `strain_energy_j`
    /// columns, over the samples up to `peak_row`: the first tenth of the way
    /// there is start-up, from there on the ratio means something.
    pub fn before_peak(curve: &Curve, peak_row: usize, mass_scale: f64, loading_mach: f64) -> QuasiStatic {
        let kinetic = curve.column("kinetic_energy_j").unwrap_or_default();
        let stored = curve.column("strain_energy_j").unwrap_or_default();
        let ratios: Vec<f64> = (0..=peak_row.min(kinetic.len().saturating_sub(1)))
            .filter(|&k| k * 10 >= peak_row && stored.get(k).is_some_and(|&e| e > 0.0))
            .map(|k| kinetic[k] / stored[k])
            .collect();
        QuasiStatic {
            max_kinetic_to_strain_energy_pre_peak: ratios.iter().cloned().fold(0.0, f64::max),
            mean_kinetic_to_strain_energy: ratios.iter().sum::<f64>() / ratios.len().max(1) as f64,
            mass_scale,
            loading_mach,
        }
    }
}

/// One curve of a plot: legend label, x column, y column.
#[derive(Clone, Debug, Serialize)]
pub struct PlotSeries {
    pub label: String,
    pub x: String,
    pub y: String,
}

/// What the test's plot shows, with unit-bearing axis labels.
#[derive(Clone, Debug, Serialize)]
pub struct PlotSpec {
    pub title: String,
    pub file: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<PlotSeries>,
}

#[derive(Clone, Debug, Serialize)]
pub struct TestOutcome {
    pub test: &'static str,
    /// Property name (with unit suffix) → value; `None` when the run did not reach it.
    pub properties: BTreeMap<String, Option<f64>>,
    /// Named outcomes that are words, not numbers (e.g. `failure_mode`).
    pub labels: BTreeMap<String, String>,
    pub curve: Curve,
    pub quasi_static: QuasiStatic,
    pub stepping: Stepping,
    pub particles: usize,
    pub bonds: usize,
    pub run: RunSummary,
    #[serde(skip)]
    pub plot: PlotSpec,
}

impl TestOutcome {
    /// Numeric properties and labels together, as `result.json` carries them.
    pub fn properties_json(&self) -> serde_json::Map<String, serde_json::Value> {
        let mut map: serde_json::Map<String, serde_json::Value> =
            self.properties.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect();
        map.extend(self.labels.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))));
        map
    }
}

pub struct Progress {
    pub fraction: f64,
    pub message: String,
}

pub struct TestContext<'a> {
    pub parameters: &'a Parameters,
    pub seed: u64,
    /// Unmodelled effects switched on (the gap diagnosis); empty for the base model.
    pub effects: &'a EffectSet,
    /// Number of VTK frames wanted over the run, if any.
    pub frames: Option<u32>,
    pub on_frame: &'a mut (dyn FnMut(&Frame) -> anyhow::Result<()> + Send),
    pub on_progress: &'a (dyn Fn(Progress) + Sync),
}

impl TestContext<'_> {
    /// Every test calls this on the scene it built, before it chooses the
    /// timestep: `strain_rate_1_s` is its nominal adhesive strain rate.
    pub fn apply_effects(&self, scene: &mut Scene, test: &str, strain_rate_1_s: f64) {
        let site = EffectSite { test, parameters: self.parameters, seed: self.seed, strain_rate_1_s };
        self.effects.apply(scene, &site);
    }
}

/// Nominal strain rate of a joint's adhesive (1/s): the loading speed over
/// the bond-line thickness, the shear rate of a lap joint's layer.
pub fn joint_strain_rate(parameters: &Parameters) -> f64 {
    parameters.joint.load_speed_m_s / (parameters.joint.adhesive_thickness_mm * 1e-3)
}

/// The nominal strain rate (1/s) of `test` under `parameters`: the bulk
/// specimen's for the UT, the adhesive layer's for every joint.
pub fn nominal_strain_rate(test: &str, parameters: &Parameters) -> f64 {
    if test == "ut" {
        crate::effects::strain_rate::ut_strain_rate(parameters)
    } else {
        joint_strain_rate(parameters)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum TestError {
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error("{0}")]
    Setup(String),
}

pub trait VirtualTest {
    fn name(&self) -> &'static str;
    /// The keys of `TestOutcome::properties`, units in their names (data-set columns).
    fn property_names(&self) -> &'static [&'static str];
    /// The specimen the test runs, before unmodelled effects.
    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError>;
    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError>;
    /// Roughly what one run costs against a UT's on the same packing: it
    /// orders runs nobody has timed yet, so that the long ones start first.
    fn relative_cost(&self) -> f64 {
        1.0
    }
}
