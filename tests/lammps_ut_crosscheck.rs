//! The UT virtual experiment on native and LAMMPS: Table 4 and five points of
//! the bulk Latin hypercube (docs/bulk_ranges.csv, samples 1, 2, 4, 6, 8),
//! within 1 % on the initial and secant moduli, 3 % on the tensile strength
//! and 5 % on the peak strain (`tests/common/ut_crosscheck.rs`).
#![cfg(feature = "lammps")]

mod common;

use common::ut_crosscheck::{compare_ut, latin_hypercube_points, run_ut, TOLERANCES};

#[test]
fn ut_properties_agree_between_native_and_lammps() {
    compare_ut("Table 4", "lammps", vec![], 1);
    for (label, set, seed) in latin_hypercube_points() {
        compare_ut(&label, "lammps", set, seed);
    }
}

#[test]
fn two_mpi_ranks_agree_with_one() {
    let serial = run_ut("lammps", Some(1), &[], 1);
    let parallel = run_ut("lammps", Some(2), &[], 1);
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
