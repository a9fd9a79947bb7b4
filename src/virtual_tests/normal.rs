//! `--test normal`: the mode I interlaminar model (paper Fig. 10(a)).

use super::traction_separation::{self, Direction, PROPERTY_NAMES};
use super::{TestContext, TestError, TestOutcome, VirtualTest};
use crate::engine::Engine;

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

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        Ok(traction_separation::run(Direction::Normal, engine, ctx)?.0)
    }
}
