//! The interlaminar models (normal and shear) on native and LAMMPS from the
//! identical scene: fracture energies within 5 % (10 % for the void-growth
//! layer in shear, whose end is bimodal), peak tractions within 3 %, for
//! cohesive (aluminium) and adhesive (PPA) interfaces and for every bond law;
//! and the joints themselves (SLJ, ENF's elastic start, DCB past its peak),
//! the SLJ and the DCB on LIGGGHTS too when it is built (`--features liggghts`).
#![cfg(feature = "lammps")]

use gepdem::config;
use gepdem::engine::EngineOptions;
use gepdem::virtual_tests::{self, TestOutcome};

fn run(test: &str, engine_name: &str, set: &[&str]) -> TestOutcome {
    std::env::set_var("GEPDEM_BIN", env!("CARGO_BIN_EXE_gepdem"));
    if let Some(worker) = option_env!("CARGO_BIN_EXE_gepdem-liggghts-worker") {
        std::env::set_var("GEPDEM_LIGGGHTS_WORKER", worker);
    }
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let parameters = config::load(None, &set).unwrap().parameters;
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().join("engine")), mpi_ranks: None };
    virtual_tests::run_quietly(test, engine_name, &options, &parameters, 1)
        .unwrap_or_else(|err| panic!("{test} on {engine_name}: {err:#}"))
}

/// Asserts that `key` of `other` (run on `engine`) is within `tolerance` of native's, relatively.
fn assert_close(what: &str, key: &str, native: &TestOutcome, other: &TestOutcome, engine: &str, tolerance: f64) {
    let (a, b) = (native.properties[key].unwrap(), other.properties[key].unwrap());
    let diff = (b - a) / a;
    println!("{what}: {key} native {a:.5} {engine} {b:.5} ({:+.3} %)", 100.0 * diff);
    assert!(diff.abs() <= tolerance, "{what} on {engine}: {key} differs by {:.3} %", 100.0 * diff);
}

/// The closest-to-Table-5 set of the void-growth law (docs/interlaminar.md).
const VOID_GROWTH: [&str; 4] =
    ["bond_law=void_growth", "sb_dilatation_sensitivity=0.15", "sb_ref_str_mpa=2.6", "sb_soft=150"];

#[test]
fn interlaminar_fracture_energies_agree_between_native_and_lammps() {
    let void_growth = VOID_GROWTH.to_vec();
    // The void-growth layer in shear ends in one of two ways, at about 6.0 or
    // 7.1 mm of slip, and a rounding-level difference picks which: at
    // timestep safeties 0.48, 0.55, 0.6 and 0.7 its G was 6.59, 6.87, 7.01,
    // 6.55 N/mm on native and 6.99, 6.65, 6.55, 6.69 on LAMMPS (means 6.75
    // and 6.72). One run of each can differ by 7 %, so that G is held to
    // 10 %, and its peak, which both modes share, to the same 3 %.
    for (test, set, g_tolerance) in [
        ("normal", vec![], 0.05),
        ("shear", vec![], 0.05),
        ("normal", vec!["adherend=ppa"], 0.05),
        ("normal", void_growth.clone(), 0.05),
        ("shear", void_growth, 0.10),
    ] {
        let (native, lammps) = (run(test, "native", &set), run(test, "lammps", &set));
        assert_eq!(native.particles, lammps.particles);
        for (key, tolerance) in [("fracture_energy_n_per_mm", g_tolerance), ("peak_traction_mpa", 0.03)] {
            assert_close(&format!("{test} {set:?}"), key, &native, &lammps, "lammps", tolerance);
        }
    }
}

/// Every external engine built, for the tests that compare all three.
fn external_engines() -> Vec<&'static str> {
    let mut engines = vec!["lammps"];
    if cfg!(feature = "liggghts") {
        engines.push("liggghts");
    }
    engines
}

/// The PPA–PPA single-lap joint, run to failure on every engine built (it
/// fails adhesively within about 1 mm): peak load and initial stiffness within
/// 5 % of native, the same failure. A short joint (20 mm free adherends of
/// three rows) at density scale ×48 (the test's own for a brittle interface is
/// ×1): this compares engines on one scene, not scales or lengths, and LAMMPS
/// takes 7–9 times native's time on a joint.
#[test]
fn slj_peak_load_agrees_across_engines() {
    let set = ["adherend=ppa", "slj.slj_free_length_mm=20", "slj.slj_adherend_rows=3", "density_scale=48"];
    let native = run("slj", "native", &set);
    for engine in external_engines() {
        let other = run("slj", engine, &set);
        assert_eq!(native.particles, other.particles);
        for key in ["peak_load_n_per_mm", "initial_stiffness_n_per_mm_per_mm"] {
            assert_close(&format!("slj {set:?}"), key, &native, &other, engine, 0.05);
        }
        assert_eq!(native.labels["failure_mode"], other.labels["failure_mode"], "slj on {engine}: failure mode");
    }
}

/// The ENF's elastic start (a 2L = 50 mm specimen, loaded 0.1 mm, long before
/// the pre-crack's faces touch): roller links, initial velocity field and the
/// bonded adherend lattices on both engines, on a coarse scene (r_min 0.2 mm,
/// three layers through the bond line, four rows per arm) that LAMMPS runs in
/// well under a minute.
#[test]
fn enf_elastic_start_agrees_between_native_and_lammps() {
    let set = [
        "enf_half_span_mm=25",
        "enf_crack_length_mm=15",
        "enf_overhang_mm=5",
        "enf_max_deflection_mm=0.1",
        "enf_sample_deflection_mm=0.005",
        "enf.enf_adherend_rows=4",
        "material.rmin_mm=0.2",
        "joint.min_layers=3",
        "density_scale=8",
    ];
    let (native, lammps) = (run("enf", "native", &set), run("enf", "lammps", &set));
    assert_eq!(native.particles, lammps.particles);
    for key in ["initial_compliance_mm_per_n_per_mm", "peak_load_n_per_mm"] {
        assert_close("enf", key, &native, &lammps, "lammps", 0.05);
    }
}

/// The DCB past its peak on every engine built, from the identical scene: a
/// coarse, short joint (r_min 0.2 mm, three layers through the bond line,
/// 50 mm long, a0 15 mm, four rows per arm, opened to 8 mm at loading Mach
/// 0.05), so that LAMMPS reaches the peak within CI's time. The native arms
/// peak near 4.9 mm; opened to only 6 mm, the G of LIGGGHTS, which peaks
/// 0.4 mm later, rested on a propagation too short to average (+5.5 %,
/// against +3.3 % to 8 mm). The peak load and
/// the CBBM fracture energy within 5 % of native (the joints and LIGGGHTS
/// issues), and the initial compliance too. The pins turn freely on every
/// engine: once the crack-tip zone softens, the arms turn faster than their
/// elastic rate, and a pin held at that rate would pass a moment.
#[test]
fn dcb_peak_load_and_fracture_energy_agree_across_engines() {
    let set = [
        "material.rmin_mm=0.2",
        "solver.quasi_static_mach=0.05",
        "joint.min_layers=3",
        "dcb.dcb_length_mm=50",
        "dcb.dcb_crack_length_mm=15",
        "dcb.dcb_adherend_rows=4",
        "dcb.dcb_max_opening_mm=8",
    ];
    let native = run("dcb", "native", &set);
    let opening = native.curve.column("opening_mm").unwrap();
    let load = native.curve.column("load_n_per_mm").unwrap();
    let peak_at = opening[load.iter().enumerate().fold(0, |best, (k, &f)| if f > load[best] { k } else { best })];
    assert!(peak_at < 6.0, "the native DCB peaks at {peak_at} mm, too near the end of the run to compare post-peak");
    for engine in external_engines() {
        let other = run("dcb", engine, &set);
        assert_eq!(native.particles, other.particles);
        for key in ["peak_load_n_per_mm", "fracture_energy_n_per_mm", "initial_compliance_mm_per_n_per_mm"] {
            assert_close("dcb", key, &native, &other, engine, 0.05);
        }
    }
}
