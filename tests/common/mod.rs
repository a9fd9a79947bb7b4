//! Shared helpers for the integration tests.
#![allow(dead_code)]

use gepdem::config::{self, Parameters};
use gepdem::engine::EngineOptions;
use gepdem::virtual_tests::{self, TestOutcome};

pub fn parameters(overrides: &[&str]) -> Parameters {
    let set: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(None, &set).expect("valid overrides").parameters
}

/// Runs a virtual test on the native engine, no frames, no progress.
pub fn run(test: &str, parameters: &Parameters, seed: u64) -> TestOutcome {
    let options = EngineOptions { threads: None, workdir: None, mpi_ranks: None };
    virtual_tests::run_quietly(test, "native", &options, parameters, seed).expect("run succeeds")
}

pub fn gepdem_bin() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_BIN_EXE_gepdem"))
}
