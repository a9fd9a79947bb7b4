//! Virtual experiments, one file each, registered by name (`--test NAME`).
//! A test builds its scene, chooses the protocol, watches the engine's
//! samples and turns them into a curve and properties. It never does I/O.

pub mod dcb;
pub mod enf;
mod interface;
pub mod interlaminar;
mod load_curve;
pub mod normal;
pub mod shear;
pub mod slj;
pub mod traction_separation;
pub mod ut;

use std::collections::BTreeMap;

pub use interface::{
    joint_strain_rate, nominal_strain_rate, Curve, PlotSeries, PlotSpec, Progress, QuasiStatic, TestContext, TestError,
    TestOutcome, VirtualTest,
};

use crate::config::Parameters;
use crate::effects::EffectSet;
use crate::engine::Frame;

type Factory = fn() -> Box<dyn VirtualTest>;

/// Tests by name. A new test is one file plus one line here.
const REGISTRY: &[(&str, Factory)] = &[
    ("ut", ut::create),
    ("normal", normal::create),
    ("shear", shear::create),
    ("interlaminar", interlaminar::create),
    ("dcb", dcb::create),
    ("slj", slj::create),
    ("enf", enf::create),
];

pub fn names() -> Vec<&'static str> {
    REGISTRY.iter().map(|(n, _)| *n).collect()
}

pub fn create(name: &str) -> anyhow::Result<Box<dyn VirtualTest>> {
    REGISTRY
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, f)| f())
        .ok_or_else(|| anyhow::anyhow!("--test {name}: unknown virtual test; available: {}", names().join(", ")))
}

/// [`VirtualTest::relative_cost`] of `test`; 1 for a name no test has.
pub fn relative_cost(test: &str) -> f64 {
    create(test).map_or(1.0, |t| t.relative_cost())
}

/// The named particle groups of the scene `test` builds (without effects),
/// e.g. to name the fixture nearest a place in a frame.
pub fn scene_groups(test: &str, parameters: &Parameters, seed: u64) -> anyhow::Result<BTreeMap<String, Vec<u32>>> {
    Ok(create(test)?.build_scene(parameters, seed)?.groups)
}

/// Runs `test` on a new `engine` without frames or progress: what campaigns,
/// crosschecks and benchmarks need.
pub fn run_quietly(
    test: &str,
    engine: &str,
    options: &crate::engine::EngineOptions,
    parameters: &Parameters,
    seed: u64,
) -> anyhow::Result<TestOutcome> {
    run_with_effects(test, engine, options, parameters, seed, &EffectSet::none())
}

/// [`run_quietly`] with unmodelled effects switched on.
pub fn run_with_effects(
    test: &str,
    engine: &str,
    options: &crate::engine::EngineOptions,
    parameters: &Parameters,
    seed: u64,
    effects: &EffectSet,
) -> anyhow::Result<TestOutcome> {
    let mut engine = crate::engine::create(engine, options)?;
    let test = create(test)?;
    let mut on_frame = |_: &Frame| Ok(());
    let on_progress = |_| {};
    let mut ctx =
        TestContext { parameters, seed, effects, frames: None, on_frame: &mut on_frame, on_progress: &on_progress };
    Ok(test.run(engine.as_mut(), &mut ctx)?)
}
