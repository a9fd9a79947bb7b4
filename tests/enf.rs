//! The end-notched flexure test (`--test enf`): its elastic start against
//! the beam model that applies to a soft bond line (two Timoshenko arms on an
//! elastic interface whose stiffnesses the interlaminar models measure), the
//! ENF compliance-based beam method against a load–deflection curve made
//! from beam theory, and the CLI's answer to bad `[enf]` keys.

mod common;

use std::process::{Command, Output};

/// A shorter ENF (2L = 50 mm, a0 = 15 mm, 5 mm overhangs) loaded only until
/// just past the load at which the empty pre-crack's faces touch, slowly
/// enough (density scale 8: about four periods of the span's first bending
/// mode before the faces touch) that the elastic start is quasi-static.
#[test]
fn enf_initial_compliance_matches_two_beams_on_an_elastic_interface_within_5_percent() {
    let parameters = common::parameters(&[
        "enf_half_span_mm=25",
        "enf_crack_length_mm=15",
        "enf_overhang_mm=5",
        "enf_max_deflection_mm=0.35",
        "enf_sample_deflection_mm=0.005",
        "density_scale=8",
    ]);
    let outcome = common::run("enf", &parameters, 1);
    let p = |k: &str| outcome.properties[k].unwrap_or_else(|| panic!("{k} missing"));
    let (measured, theory) = (p("initial_compliance_mm_per_n_per_mm"), p("beam_theory_compliance_mm_per_n_per_mm"));
    let (e, nu): (f64, f64) = (70e9, 0.3);
    let bonded = gepdem::joint_theory::enf_compliance_perfect_bond(15e-3, 25e-3, 3e-3, e, e / (2.0 * (1.0 + nu))) * 1e6;
    let error = measured / theory - 1.0;
    println!(
        "ENF 2L = 50 mm, a0 = 15 mm, {} particles: initial compliance {measured:.5} mm per N/mm, two beams on an \
         elastic interface {theory:.5} ({:+.2} %), perfectly bonded beam theory {bonded:.5}",
        outcome.particles,
        100.0 * error
    );
    assert!(error.abs() < 0.05, "initial compliance {measured} against {theory} ({:+.2} %)", 100.0 * error);
}

/// ENF compliance of a perfectly bonded specimen per unit width, written out
/// here on its own: C(a) = (3a³ + 2L³)/(8Eh³) + 3L/(10Gh).
fn compliance(a: f64, l: f64, h: f64, e: f64, g: f64) -> f64 {
    (3.0 * a.powi(3) + 2.0 * l.powi(3)) / (8.0 * e * h.powi(3)) + 3.0 * l / (10.0 * g * h)
}

#[test]
fn cbbm_recovers_the_fracture_energy_of_a_beam_theory_curve_with_a_growing_crack() {
    let (e, g, h, l, a0, g_c) = (70e9_f64, 26.9e9_f64, 3e-3_f64, 50e-3_f64, 30e-3_f64, 6500.0_f64);
    // Linear up to the load at which G = 9P²a²/(16Eh³) reaches G_c, then the crack grows at G = G_c.
    let critical = |a: f64| (16.0 * e * h.powi(3) * g_c / (9.0 * a * a)).sqrt();
    let mut load = Vec::new();
    let mut deflection = Vec::new();
    for k in 1..=50 {
        let p = critical(a0) * k as f64 / 50.0;
        load.push(p);
        deflection.push(compliance(a0, l, h, e, g) * p);
    }
    let growing: Vec<f64> = (1..=40).map(|k| a0 + (0.95 * l - a0) * k as f64 / 40.0).collect();
    for &a in &growing {
        load.push(critical(a));
        deflection.push(compliance(a, l, h, e, g) * critical(a));
    }
    let c0 = deflection[0] / load[0];
    let cbbm = gepdem::reduction::cbbm::cbbm_enf(
        &load,
        &deflection,
        c0,
        a0,
        l,
        h,
        gepdem::reduction::cbbm::ArmModuli { shear_pa: Some(g), ..Default::default() },
    )
    .expect("a positive bending compliance");
    assert!((cbbm.flexural_modulus_pa / e - 1.0).abs() < 1e-9, "E_f = {} Pa", cbbm.flexural_modulus_pa);
    for (k, &a) in growing.iter().enumerate() {
        let (ae, g_ii) = (cbbm.equivalent_crack_m[50 + k], cbbm.energy_release_rate_j_m2[50 + k]);
        assert!((ae / a - 1.0).abs() < 1e-9, "a_e = {ae} m against a = {a} m");
        assert!((g_ii / g_c - 1.0).abs() < 1e-9, "G_II = {g_ii} J/m² at a = {a} m against {g_c}");
    }
    // Before the crack grows, the equivalent crack is a0 and G grows with P².
    let g_half = cbbm.energy_release_rate_j_m2[24];
    assert!((g_half / (0.25 * g_c) - 1.0).abs() < 1e-9, "G at half the critical load: {g_half}");
}

fn simulate(args: &[&str]) -> Output {
    let out = tempfile::tempdir().unwrap();
    let mut all = vec!["simulate", "--test", "enf", "--out", out.path().to_str().unwrap()];
    all.extend_from_slice(args);
    Command::new(common::gepdem_bin()).args(&all).output().expect("gepdem runs")
}

#[test]
fn bad_enf_keys_are_refused_with_the_key_and_its_rule() {
    for (set, needles) in [
        ("enf_crack_length_mm=60", vec!["enf.enf_crack_length_mm", "shorter than enf.enf_half_span_mm"]),
        ("enf_adherend_rows=2", vec!["enf.enf_adherend_rows", "≥ 3"]),
        ("enf_half_span_mm=-5", vec!["enf.enf_half_span_mm", "must be > 0"]),
        ("enf_overhang_mm=-1", vec!["enf.enf_overhang_mm", "≥ 0"]),
        ("enf_stop_fraction_of_peak=1.5", vec!["enf.enf_stop_fraction_of_peak", "[0, 1]"]),
        ("enf_sample_deflection_mm=20", vec!["enf.enf_sample_deflection_mm", "below enf.enf_max_deflection_mm"]),
        ("enf.enf_span_mm=100", vec!["enf.enf_span_mm", "enf_half_span_mm"]),
        ("enf_width_mm=wide", vec!["enf_width_mm"]),
    ] {
        let o = simulate(&["--set", set]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "--set {set}: exit status {:?}, stderr: {err}", o.status.code());
        assert!(!err.contains("panicked"), "--set {set}: panic: {err}");
        for n in needles {
            assert!(err.contains(n), "--set {set}: stderr lacks `{n}`: {err}");
        }
    }
}
