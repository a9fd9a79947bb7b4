//! `--test normal`: the mode I interlaminar model (paper Fig. 10(a)).

use super::interface::{TestContext, TestError, TestOutcome, VirtualTest};
use super::traction_separation::{self, Direction, PROPERTY_NAMES};
use crate::config::Parameters;
use crate::engine::Engine;
use crate::scene::Scene;

pub struct NormalInterlaminar;

pub fn create() -> Box<dyn VirtualTest> {
    Box::new(NormalInterlaminar)
}

impl VirtualTest for NormalInterlaminar {
    fn name(&self) -> &'static str {
        "normal"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &PROPERTY_NAMES
    }

    /// Its runs take 0.06–0.08 s where a UT on the same packing takes 0.2 s
    /// (the quick budget of `reproduce`).
    fn relative_cost(&self) -> f64 {
        0.4
    }

    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
        traction_separation::build_scene(parameters, seed)
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        Ok(traction_separation::run(Direction::Normal, engine, ctx)?.0)
    }
}
