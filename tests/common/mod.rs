//! Shared helpers for the integration tests.
#![allow(dead_code)]

use gepdem::config::{self, Parameters};
use gepdem::engine::{self, EngineOptions};
use gepdem::virtual_tests::{self, TestContext, TestOutcome};

pub fn parameters(overrides: &[&str]) -> Parameters {
    let set: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(None, &set).expect("valid overrides").parameters
}

/// Runs a virtual test on the native engine, no frames, no progress.
pub fn run(test: &str, parameters: &Parameters, seed: u64) -> TestOutcome {
    let mut engine =
        engine::create("native", &EngineOptions { threads: None, workdir: None, mpi_ranks: None }).unwrap();
    let test = virtual_tests::create(test).unwrap();
    let mut on_frame = |_: &gepdem::engine::Frame| Ok(());
    let on_progress = |_| {};
    let mut ctx = TestContext { parameters, seed, frames: None, on_frame: &mut on_frame, on_progress: &on_progress };
    test.run(engine.as_mut(), &mut ctx).expect("run succeeds")
}

pub fn gepdem_bin() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_BIN_EXE_gepdem"))
}
