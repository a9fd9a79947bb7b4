//! `--test shear`: the mode II interlaminar model (paper Fig. 10(b)).

use super::traction_separation::{self, Direction, PROPERTY_NAMES};
use super::{TestContext, TestError, TestOutcome, VirtualTest};
use crate::engine::Engine;

pub struct ShearInterlaminar;

pub fn create() -> Box<dyn VirtualTest> {
    Box::new(ShearInterlaminar)
}

impl VirtualTest for ShearInterlaminar {
    fn name(&self) -> &'static str {
        "shear"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &PROPERTY_NAMES
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        Ok(traction_separation::run(Direction::Shear, engine, ctx)?.0)
    }
}
