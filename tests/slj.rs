//! The single-lap joint: its elastic shear-stress concentration against
//! Goland–Reissner, the failure mode from where bonds broke, and bad input.

mod common;

use gepdem::adherend;
use gepdem::config::SectionConfig;
use gepdem::joint_theory::goland_reissner_shear_concentration;
use gepdem::virtual_tests::slj::SljConfig;

/// Slope of the `shear` interlaminar model's elastic traction–separation
/// line (Pa per m of slip): the layer's shear stiffness per unit area,
/// k_s = G_a/t_a. Least squares with an intercept over 0.05–0.3 mm of slip,
/// clear of the grips' start-up transient.
fn layer_shear_stiffness(overrides: &[&str]) -> f64 {
    let mut set = overrides.to_vec();
    set.push("joint.max_separation_mm=0.3");
    let p = common::parameters(&set);
    let o = common::run("shear", &p, 1);
    let s = o.curve.column("separation_mm").unwrap();
    let t = o.curve.column("traction_mpa").unwrap();
    let points: Vec<(f64, f64)> = s.iter().zip(&t).filter(|(&x, _)| x > 0.05).map(|(&x, &y)| (x, y)).collect();
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let k = sxy / sxx * 1e9; // MPa/mm → Pa/m
    println!("{overrides:?}: layer shear stiffness {k:.4e} Pa/m");
    k
}

/// The DE overlap's peak-to-average shear (slip) against Goland–Reissner at
/// the load the DE joint carried, for the given adhesive.
fn concentration(overrides: &[&str]) -> (f64, f64) {
    let mut set = overrides.to_vec();
    set.push("slj.slj_max_displacement_mm=0.22");
    // The elastic state at 0.2 mm: a density scale that lets the adherends
    // stretch to it (the test's own scale is set by the time to the peak).
    set.push("solver.density_scale=10");
    let p = common::parameters(&set);
    let o = common::run("slj", &p, 1);
    let measured = o.properties["shear_peak_to_average"].expect("the elastic probe was reached");
    let d = o.curve.column("displacement_mm").unwrap();
    let load = o.curve.column("load_n_per_mm").unwrap();
    let k = d.iter().position(|&x| x >= gepdem::virtual_tests::slj::ELASTIC_PROBE_DISPLACEMENT_MM).unwrap();
    let al = adherend::material("aluminium").unwrap();
    let theory = goland_reissner_shear_concentration(
        0.5 * SljConfig::of(&p).slj_overlap_mm * 1e-3,
        SljConfig::of(&p).slj_adherend_thickness_mm * 1e-3,
        al.youngs_modulus_gpa * 1e9,
        al.poisson_ratio,
        layer_shear_stiffness(overrides),
        load[k] * 1e3,
    );
    (measured, theory)
}

#[test]
fn elastic_shear_concentration_matches_goland_reissner() {
    // The soft Table 4 adhesive shears almost uniformly (λc ≪ 1); one 300
    // times stiffer and stronger concentrates the shear towards the overlap
    // ends (λc ≈ 1): both must follow the theory within 10 %. (At 1000× the
    // lattice's bonds to its skin are no longer stiff against the adhesive,
    // and the model falls 26 % short: docs/joints.md.)
    for overrides in [&[][..], &["material.sb_emod_mpa=300", "material.sb_ref_str_mpa=630"][..]] {
        let (measured, theory) = concentration(overrides);
        println!("{overrides:?}: DE peak/average {measured:.3}, Goland–Reissner {theory:.3}");
        assert!(
            (measured / theory - 1.0).abs() < 0.10,
            "{overrides:?}: DE {measured:.3} vs Goland–Reissner {theory:.3}"
        );
    }
}

#[test]
fn bad_slj_input_names_the_key() {
    for (set, key) in [
        ("slj.slj_overlap_mm=-1", "slj.slj_overlap_mm"),
        ("slj.slj_adherend_rows=1", "slj.slj_adherend_rows"),
        ("joint.adherend_modulus_gpa=0", "joint.adherend_modulus_gpa"),
        ("slj.slj_overlap_mmm=3", "slj_overlap_mmm"),
    ] {
        let out = std::process::Command::new(common::gepdem_bin())
            .args(["simulate", "--test", "slj", "--out"])
            .arg(std::env::temp_dir().join("gepdem-slj-bad"))
            .args(["--set", set])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{set} was accepted");
        assert!(err.contains(key), "{set}: the message does not name {key}: {err}");
        assert!(!err.contains("panicked"), "{set}: {err}");
    }
}
