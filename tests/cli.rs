//! The command line as a user meets it: bad input, blow-ups, determinism.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn gepdem(args: &[&str]) -> Output {
    Command::new(common::gepdem_bin()).args(args).output().expect("gepdem runs")
}

/// `gepdem simulate ARGS --out DIR`.
fn simulate(out: &tempfile::TempDir, args: &[&str]) -> Output {
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out.path().to_str().unwrap()]);
    gepdem(&all)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit status 2, no panic, and a message containing every `needle`.
fn assert_input_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "exit status {:?}, stderr: {err}", o.status.code());
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
}

fn out_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(name).tempdir().unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn unknown_key_in_a_file_names_the_key_and_line() {
    let d = out_dir("unknown");
    let file = write(d.path(), "p.toml", "[material]\nsb_emod_mpa = 2.0\nsb_emodd_mpa = 3.0\n");
    let o = simulate(&d, &["--params", &file]);
    assert_input_error(&o, &["unknown key `material.sb_emodd_mpa`", "p.toml:3", "sb_emod_mpa"]);
}

#[test]
fn unknown_section_and_unknown_override_are_named() {
    let d = out_dir("section");
    let file = write(d.path(), "p.toml", "[materials]\nsb_emod_mpa = 2.0\n");
    let o = simulate(&d, &["--params", &file]);
    assert_input_error(&o, &["unknown key `materials`", "p.toml:1"]);
    let o = simulate(&d, &["--set", "sb_emodd_mpa=2"]);
    assert_input_error(&o, &["sb_emodd_mpa", "--set sb_emodd_mpa=2"]);
}

#[test]
fn out_of_range_parameters_are_refused_with_their_rule() {
    let d = out_dir("range");
    for (set, needles) in [
        ("rmin_mm=-0.1", ["material.rmin_mm", "must be > 0"]),
        ("porosity=1.0", ["material.porosity", "[0, 1)"]),
        ("alpha_a=0.8", ["material.alpha_a", "≥ 1"]),
        ("bond_law=plastic", ["material.bond_law", "expected `soft` or `void_growth`"]),
        (
            "sb_dilatation_sensitivity=0.3",
            ["material.sb_dilatation_sensitivity", "read only by bond_law = \"void_growth\""],
        ),
    ] {
        let o = simulate(&d, &["--set", set]);
        assert_input_error(&o, &needles);
        assert!(stderr(&o).contains(&format!("--set {set}")), "origin not named: {}", stderr(&o));
    }
    let file = write(d.path(), "p.toml", "[material]\nporosity = 1.5\n");
    let o = simulate(&d, &["--params", &file]);
    assert_input_error(&o, &["material.porosity", "p.toml:2"]);
}

#[test]
fn malformed_toml_reports_the_line() {
    let d = out_dir("malformed");
    let file = write(d.path(), "bad.toml", "[material]\nsb_emod_mpa = = 2\n");
    let o = simulate(&d, &["--params", &file]);
    assert_input_error(&o, &["malformed TOML", "bad.toml", "line 2"]);
}

#[test]
fn wrong_value_type_names_the_key() {
    let d = out_dir("type");
    let file = write(d.path(), "t.toml", "[material]\nsb_kratio = \"three\"\n");
    let o = simulate(&d, &["--params", &file]);
    assert_input_error(&o, &["sb_kratio", "t.toml:2"]);
}

#[test]
fn missing_parameter_file_is_named() {
    let d = out_dir("missing");
    let o = simulate(&d, &["--params", "/nonexistent/p.toml"]);
    assert_input_error(&o, &["/nonexistent/p.toml", "cannot read"]);
}

#[test]
fn engines_not_built_say_what_to_install() {
    let d = out_dir("engine");
    let o = simulate(&d, &["--engine", "liggghts"]);
    assert_input_error(&o, &["libliggghts-dev", "--features liggghts"]);
    #[cfg(not(feature = "lammps"))]
    {
        let o = simulate(&d, &["--engine", "lammps"]);
        assert_input_error(&o, &["liblammps-dev", "--features lammps"]);
    }
    let o = simulate(&d, &["--engine", "pfc"]);
    assert_input_error(&o, &["unknown engine", "native"]);
}

#[test]
fn timestep_above_critical_is_detected_and_no_result_is_written() {
    let d = out_dir("unstable");
    // The default UT specimen's critical timestep is about 1e-5 s.
    let o = simulate(&d, &["--set", "timestep_s=2e-4"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("numerical instability") && err.contains("timestep_s"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!d.path().join("result.json").exists(), "a failed run must not leave result.json");
    let failure: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("failure.json")).unwrap()).unwrap();
    assert_eq!(failure["status"], "failed");
}

fn result_without_timing(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("timing");
    v
}

#[test]
fn results_are_identical_for_one_and_two_threads() {
    let (a, b) = (out_dir("t1"), out_dir("t2"));
    for (dir, threads) in [(&a, "1"), (&b, "2")] {
        let o = simulate(dir, &["--seed", "7", "--threads", threads]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (ra, rb) = (result_without_timing(a.path()), result_without_timing(b.path()));
    assert!(ra["properties"]["tensile_strength_mpa"].as_f64().unwrap() > 0.0);
    assert_eq!(ra, rb, "result.json differs between --threads 1 and --threads 2");
    let curve = |d: &Path| std::fs::read_to_string(d.join("curve.csv")).unwrap();
    assert_eq!(curve(a.path()), curve(b.path()));
}

#[test]
fn different_seeds_give_different_packings() {
    let p = common::parameters(&["length_mm=4", "width_mm=2", "gauge_length_mm=2"]);
    let a = gepdem::virtual_tests::ut::build_scene(&p, 1).unwrap();
    let b = gepdem::virtual_tests::ut::build_scene(&p, 2).unwrap();
    assert_ne!(a.particles, b.particles);
    assert_eq!(a, gepdem::virtual_tests::ut::build_scene(&p, 1).unwrap());
}
