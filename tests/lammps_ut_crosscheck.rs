//! The UT virtual experiment on native and LAMMPS: Table 4 and five points of
//! the bulk Latin hypercube (docs/bulk_ranges.csv, samples 1, 2, 4, 6, 8),
//! within the issue-3 tolerances.
#![cfg(feature = "lammps")]

use gepdem::config;
use gepdem::engine::EngineOptions;
use gepdem::virtual_tests::{self, TestOutcome};

fn run(engine_name: &str, set: &[String], seed: u64) -> TestOutcome {
    run_on(engine_name, None, set, seed)
}

fn run_on(engine_name: &str, mpi_ranks: Option<u32>, set: &[String], seed: u64) -> TestOutcome {
    std::env::set_var("GEPDEM_BIN", env!("CARGO_BIN_EXE_gepdem"));
    let parameters = config::load(None, set).unwrap().parameters;
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().join("engine")), mpi_ranks };
    virtual_tests::run_quietly("ut", engine_name, &options, &parameters, seed)
        .unwrap_or_else(|err| panic!("{engine_name}: {err:#}"))
}

/// (keys of Table 2, values) for the chosen Latin-hypercube samples.
const KEYS: [&str; 7] = ["sb_emod_mpa", "sb_kratio", "sb_rmul", "sb_ref_str_mpa", "rmin_mm", "alpha_a", "beta"];
const POINTS: [(u64, [f64; 7]); 5] = [
    (1, [3.627932, 5.902553, 1.349980, 6.769763, 0.197481, 1.340449, 0.875232]),
    (2, [5.737468, 7.511233, 1.787614, 1.145207, 0.102464, 1.297101, 0.284859]),
    (4, [5.911099, 4.779080, 0.996367, 8.231549, 0.183899, 1.431846, 0.594124]),
    (6, [2.969019, 8.319893, 0.812412, 3.320527, 0.144479, 1.483289, 0.520532]),
    (8, [3.937516, 2.391014, 1.453316, 3.114170, 0.176584, 1.131809, 0.230504]),
];

/// Property, relative tolerance (issue 3).
const TOLERANCES: [(&str, f64); 4] = [
    ("initial_modulus_mpa", 0.01),
    ("secant_modulus_mpa", 0.01),
    ("tensile_strength_mpa", 0.03),
    ("peak_strain", 0.05),
];

fn compare(label: &str, set: Vec<String>, seed: u64) {
    let native = run("native", &set, seed);
    let lammps = run("lammps", &set, seed);
    for (key, tolerance) in TOLERANCES {
        let (a, b) = (native.properties[key], lammps.properties[key]);
        match (a, b) {
            (Some(a), Some(b)) => {
                let diff = (b - a) / a;
                println!("{label}: {key} native {a:.5} lammps {b:.5} ({:+.3} %)", 100.0 * diff);
                assert!(diff.abs() <= tolerance, "{label}: {key} differs by {:.3} %", 100.0 * diff);
            }
            (None, None) => println!("{label}: {key} not reached on either engine"),
            _ => panic!("{label}: {key} reached on one engine only: {a:?} vs {b:?}"),
        }
    }
}

#[test]
fn ut_properties_agree_between_native_and_lammps() {
    compare("Table 4", vec![], 1);
    for (sample, values) in POINTS {
        let set = KEYS.iter().zip(values).map(|(k, v)| format!("{k}={v}")).collect();
        compare(&format!("LHS sample {sample}"), set, sample + 1);
    }
}

#[test]
fn two_mpi_ranks_agree_with_one() {
    let serial = run_on("lammps", Some(1), &[], 1);
    let parallel = run_on("lammps", Some(2), &[], 1);
    for (key, tolerance) in TOLERANCES {
        let (a, b) = (serial.properties[key].unwrap(), parallel.properties[key].unwrap());
        let diff = (b - a) / a;
        println!("Table 4, LAMMPS -np 1 vs -np 2: {key} {a:.5} vs {b:.5} ({:+.3} %)", 100.0 * diff);
        assert!(diff.abs() <= tolerance, "{key} differs by {:.3} % between 1 and 2 ranks", 100.0 * diff);
    }
}

#[test]
fn mpirun_of_gepdem_itself_runs_decomposed_and_only_rank_0_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = std::process::Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-np", "2"])
        .arg(env!("CARGO_BIN_EXE_gepdem"))
        .args(["simulate", "--engine", "lammps", "--set", "max_strain=0.2", "--out"])
        .arg(&out)
        .output()
        .expect("mpirun (openmpi-bin)");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}{}", stdout, String::from_utf8_lossy(&o.stderr));
    assert_eq!(stdout.matches("ut finished").count(), 1, "only rank 0 reports: {stdout}");
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(result["mpi_ranks"], 2);
    let log = std::fs::read_to_string(out.join("engine/log.lammps")).unwrap();
    assert!(log.contains("on 2 procs"), "LAMMPS did not decompose the domain");
}

/// A relative --out, as `reproduce` passes to its stages: the LAMMPS worker
/// must not resolve the engine folder twice.
#[test]
fn a_relative_output_folder_works_on_lammps() {
    let tmp = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gepdem"))
        .args([
            "simulate",
            "--test",
            "ut",
            "--engine",
            "lammps",
            "--set",
            "material.rmin_mm=0.3",
            "--out",
            "relative/ut",
        ])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("relative/ut/result.json")).unwrap()).unwrap();
    let strength = result["properties"]["tensile_strength_mpa"].as_f64().unwrap();
    assert!(strength > 0.5 && strength < 5.0, "f_t {strength} MPa");
}
