//! The UT crosscheck of an external engine against native: the points and
//! tolerances shared by the LAMMPS and LIGGGHTS tests.
#![allow(dead_code)]

use gepdem::config;
use gepdem::engine::EngineOptions;
use gepdem::virtual_tests::{self, TestOutcome};

pub fn run_ut(engine_name: &str, mpi_ranks: Option<u32>, set: &[String], seed: u64) -> TestOutcome {
    super::small_systems::use_worker();
    let parameters = config::load(None, set).unwrap().parameters;
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().join("engine")), mpi_ranks };
    virtual_tests::run_quietly("ut", engine_name, &options, &parameters, seed)
        .unwrap_or_else(|err| panic!("{engine_name}: {err:#}"))
}

/// (keys of Table 2, values) for the chosen Latin-hypercube samples.
pub const KEYS: [&str; 7] = ["sb_emod_mpa", "sb_kratio", "sb_rmul", "sb_ref_str_mpa", "rmin_mm", "alpha_a", "beta"];
pub const POINTS: [(u64, [f64; 7]); 5] = [
    (1, [3.627932, 5.902553, 1.349980, 6.769763, 0.197481, 1.340449, 0.875232]),
    (2, [5.737468, 7.511233, 1.787614, 1.145207, 0.102464, 1.297101, 0.284859]),
    (4, [5.911099, 4.779080, 0.996367, 8.231549, 0.183899, 1.431846, 0.594124]),
    (6, [2.969019, 8.319893, 0.812412, 3.320527, 0.144479, 1.483289, 0.520532]),
    (8, [3.937516, 2.391014, 1.453316, 3.114170, 0.176584, 1.131809, 0.230504]),
];

/// Property, relative tolerance (the same as `gepdem crosscheck`'s defaults).
pub const TOLERANCES: [(&str, f64); 4] = [
    ("initial_modulus_mpa", 0.01),
    ("secant_modulus_mpa", 0.01),
    ("tensile_strength_mpa", 0.03),
    ("peak_strain", 0.05),
];

/// The `--set` overrides of each Latin-hypercube point, with its label and seed.
pub fn latin_hypercube_points() -> Vec<(String, Vec<String>, u64)> {
    POINTS
        .iter()
        .map(|(sample, values)| {
            let set = KEYS.iter().zip(values).map(|(k, v)| format!("{k}={v}")).collect();
            (format!("LHS sample {sample}"), set, sample + 1)
        })
        .collect()
}

/// Runs UT on native and on `engine` and asserts every property within its tolerance.
pub fn compare_ut(label: &str, engine: &str, set: Vec<String>, seed: u64) {
    let started = std::time::Instant::now();
    let native = run_ut("native", None, &set, seed);
    let native_s = started.elapsed().as_secs_f64();
    let other = run_ut(engine, None, &set, seed);
    println!("{label}: native {native_s:.1} s, {engine} {:.1} s", started.elapsed().as_secs_f64() - native_s);
    for (key, tolerance) in TOLERANCES {
        let (a, b) = (native.properties[key], other.properties[key]);
        match (a, b) {
            (Some(a), Some(b)) => {
                let diff = (b - a) / a;
                println!("{label}: {key} native {a:.5} {engine} {b:.5} ({:+.3} %)", 100.0 * diff);
                assert!(diff.abs() <= tolerance, "{label}: {key} differs by {:.3} %", 100.0 * diff);
            }
            (None, None) => println!("{label}: {key} not reached on either engine"),
            _ => panic!("{label}: {key} reached on one engine only: {a:?} vs {b:?}"),
        }
    }
}
