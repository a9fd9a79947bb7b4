//! The interlaminar models (paper Fig. 10): the traction–separation reading,
//! the layer geometry, the trends of the paper's Table 5, and bad joint input.

mod common;

use gepdem::reduction::traction_separation::{traction_separation, TRAPEZOIDAL_PLATEAU};
use gepdem::specimen::joint::{self, ADHEREND_BOTTOM, ADHEREND_TOP, ADHESIVE};

#[test]
fn fracture_energy_is_the_area_to_the_threshold_for_triangular_and_trapezoidal_laws() {
    // Triangle: 0 → 2 MPa at 0.5 mm → 0 at 1.5 mm. To 10 % of the peak the
    // area is the whole ½·2·1.5 less the tail triangle ½·0.2·0.1.
    let s: Vec<f64> = (0..=1500).map(|k| k as f64 * 1e-3).collect();
    let tri: Vec<f64> = s.iter().map(|&x| if x <= 0.5 { 4.0 * x } else { 2.0 * (1.5 - x) }).collect();
    let r = traction_separation(&s, &tri, 0.1).unwrap();
    assert!((r.fracture_energy_n_per_mm - (1.5 - 0.01)).abs() < 1e-4, "{r:?}");
    assert!((r.peak_traction_mpa - 2.0).abs() < 1e-9 && (r.separation_at_peak_mm - 0.5).abs() < 1e-9);
    assert!((r.separation_at_failure_mm - 1.4).abs() < 1e-6);
    assert!(r.plateau_fraction < TRAPEZOIDAL_PLATEAU);
    // Trapezoid: up to 1 MPa at 0.1 mm, flat to 1.0 mm, down to 0 at 1.1 mm.
    let trap: Vec<f64> = s
        .iter()
        .map(|&x| {
            if x <= 0.1 {
                10.0 * x
            } else if x <= 1.0 {
                1.0
            } else {
                (10.0 * (1.1 - x)).max(0.0)
            }
        })
        .collect();
    let r = traction_separation(&s, &trap, 0.1).unwrap();
    let want = 0.05 + 0.9 + (0.05 - 0.5 * 0.1 * 0.01);
    assert!((r.fracture_energy_n_per_mm - want).abs() < 1e-4, "{r:?} vs {want}");
    assert!(r.plateau_fraction > 0.8 && r.plateau_fraction > TRAPEZOIDAL_PLATEAU);
    // A curve that never comes down has no fracture energy yet.
    assert!(traction_separation(&s[..400], &tri[..400], 0.1).is_none());
}

#[test]
fn the_layer_holds_five_particle_layers_and_bonds_to_both_adherends() {
    for thickness in ["0.1", "0.56", "1.0"] {
        let p = common::parameters(&[&format!("adhesive_thickness_mm={thickness}")]);
        let rmin = joint::layer_rmin_mm(&p).unwrap();
        let t: f64 = thickness.parse().unwrap();
        assert!(t / (rmin * (1.0 + p.material.alpha_a)) >= 5.0 - 1e-9, "{thickness} mm: r_min {rmin}");
        assert!(rmin <= p.material.rmin_mm);
        let scene = joint::layer_between_rigid_adherends(&p, 1).unwrap();
        let adhesive = scene.group(ADHESIVE).len();
        // Mean-diameter layers actually in the packing.
        let mean_d = 2.0 * scene.group(ADHESIVE).iter().map(|&i| scene.particles[i as usize].radius_m).sum::<f64>()
            / adhesive as f64;
        assert!(t * 1e-3 / mean_d >= 5.0, "{thickness} mm holds {} layers", t * 1e-3 / mean_d);
        for (group, material) in
            [(ADHEREND_BOTTOM, joint::INTERFACE_BOTTOM_BOND), (ADHEREND_TOP, joint::INTERFACE_TOP_BOND)]
        {
            let row = scene.group(group);
            let bonded = scene.bonds.iter().filter(|b| b.material == material && row.contains(&b.j)).count();
            assert!(
                bonded >= row.len() / 2,
                "{thickness} mm: only {bonded} interface bonds to {} {group} particles",
                row.len()
            );
        }
    }
}

fn g(overrides: &[&str]) -> (f64, f64) {
    let p = common::parameters(overrides);
    let o = common::run("interlaminar", &p, 1);
    let get = |k: &str| o.properties[k].unwrap_or_else(|| panic!("{k} not reached with {overrides:?}"));
    (get("mode_i_fracture_energy_n_per_mm"), get("mode_ii_fracture_energy_n_per_mm"))
}

#[test]
fn fracture_energy_follows_strength_and_the_weaker_ppa_interface_gives_less() {
    let (gi_weak, gii_weak) = g(&["sb_ref_str_mpa=1.0"]);
    let (gi, gii) = g(&["sb_ref_str_mpa=2.1"]);
    assert!(gi > 1.5 * gi_weak && gii > 1.5 * gii_weak, "G_I {gi_weak} → {gi}, G_II {gii_weak} → {gii}");
    // Table 5: PPA–PPA (adhesive failure) 0.95 N/mm against AL–AL's 2.11.
    let (gi_ppa, _) = g(&["adherend=ppa"]);
    assert!(gi_ppa < 0.7 * gi, "PPA {gi_ppa} against aluminium {gi}");
    // The normal law is trapezoidal (Fig. 10(a)).
    let p = common::parameters(&[]);
    let o = common::run("normal", &p, 1);
    assert!(o.properties["plateau_fraction"].unwrap() > TRAPEZOIDAL_PLATEAU);
}

#[test]
fn bad_joint_input_names_what_is_wrong() {
    let bin = common::gepdem_bin();
    let tmp = tempfile::tempdir().unwrap();
    for (set, needle) in [
        ("adherend=titanium", "unknown adherend material `titanium`; known: aluminium, ppa"),
        ("adhesive_thickness_mm=0.005", "cannot hold joint.min_layers = 5 particle layers"),
        ("adhesive_thickness_mm=20", "is not thinner than its bond line (10 mm)"),
    ] {
        let o = std::process::Command::new(&bin)
            .args(["simulate", "--test", "normal", "--set", set, "--out"])
            .arg(tmp.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle), "{set}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Fig. 18: G_IC rises with the adhesive thickness, from about 0.58 N/mm at
/// 0.1 mm to 3.32 N/mm at 0.9 mm in the paper (a ratio of 5.7), with the
/// interlaminar calibration (f_r 1.57 MPa, β 0.39; docs/interlaminar.md).
#[test]
fn thickness_study_shows_fracture_energy_rising_with_thickness() {
    let tmp = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(common::gepdem_bin())
        .args([
            "study",
            "thickness",
            "--part",
            "fracture",
            "--set",
            "sb_ref_str_mpa=1.5688",
            "--set",
            "beta=0.3888",
            "--out",
        ])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("thickness.json")).unwrap()).unwrap();
    assert_eq!(t["mode_i_rises_with_thickness"], serde_json::json!(true));
    assert_eq!(t["mode_ii_rises_with_thickness"], serde_json::json!(true));
    let g = |k: usize| t["points"][k]["mode_i_fracture_energy_n_per_mm"].as_f64().unwrap();
    let (thin, thick) = (g(0), g(8));
    assert!(thick / thin > 4.0, "G_IC 0.1 mm {thin}, 0.9 mm {thick}");
    assert!((thick - 3.32).abs() / 3.32 < 0.25, "G_IC at 0.9 mm {thick} against the paper's 3.32 N/mm");
    assert!(tmp.path().join("fracture_energy_vs_thickness.svg").is_file());
    // A second run resumes from the kept points instead of recomputing them.
    let again = std::process::Command::new(common::gepdem_bin())
        .args([
            "study",
            "thickness",
            "--part",
            "fracture",
            "--set",
            "sb_ref_str_mpa=1.5688",
            "--set",
            "beta=0.3888",
            "--out",
        ])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(again.status.success());
    let t2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("thickness.json")).unwrap()).unwrap();
    assert_eq!(t["points"], t2["points"]);
}
