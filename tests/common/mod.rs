//! Shared helpers for the integration tests.
#![allow(dead_code)]

pub mod small_systems;
pub mod ut_crosscheck;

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

/// `gepdem twin` of the cheap diagnosis set (UT and the two interlaminar
/// models on a coarse packing, shear held out, 3 specimens, 1 % noise) with
/// `effects` withheld, into `dir`.
/// A twin on the generating model itself (`--exact-model`): what the
/// diagnosis's machinery is checked on. `realistic_rate_twin` faces a
/// calibrated model.
pub fn cheap_twin(dir: &std::path::Path, effects: &str) -> std::process::Output {
    std::process::Command::new(gepdem_bin())
        .args(["twin", "--exact-model", "--effects", effects, "--tests", "ut,normal,shear", "--held-out", "shear"])
        .args(["--specimens", "3", "--noise", "0.01", "--seed", "5", "--set", "material.rmin_mm=0.2", "--out"])
        .arg(dir)
        .output()
        .unwrap()
}

const SECTIONS: [&str; 10] = [
    "summary",
    "bulk-campaign",
    "bulk-models",
    "sensitivity",
    "bulk-calibration",
    "interlaminar",
    "validation",
    "thickness",
    "diagnosis",
    "reproduce",
];

/// Every section, the engine named, the quick label, no missing figure, and
/// the paper's numbers beside ours.
pub fn assert_report_structure(html: &str, engine: &str) {
    for id in SECTIONS {
        assert!(html.contains(&format!("<section id=\"{id}\">")), "section {id} missing");
    }
    assert!(html.contains(&format!("Engine: {engine}.")), "the report does not name the engine {engine}");
    assert!(html.contains("Quick run: coarse packings"), "the quick run is not labelled");
    assert!(!html.contains("Figure missing"), "a figure is missing");
    for paper_number in ["0.3 – 11.4", "≥ 0.92", "2.11", "6.5", "680 – 750", "Table 4: K"] {
        assert!(html.contains(paper_number), "the paper's {paper_number} is not in the report");
    }
}
