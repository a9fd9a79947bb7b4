//! The DCB (`--test dcb`): the beam-on-foundation formulas, the CBBM data
//! reduction against closed forms, and the simulated initial compliance
//! against Kanninen's beam on an elastic foundation (joints issue: within 5 %).

mod common;

use gepdem::joint_theory::DcbOnFoundation;
use gepdem::reduction::cbbm::{cbbm_dcb, crack_length_correction, ArmModuli};

fn beam(k: f64) -> DcbOnFoundation {
    // Aluminium arms 3 mm thick, a = 35 mm (the default specimen).
    DcbOnFoundation { a_m: 35e-3, h_m: 3e-3, e_pa: 70e9, g_pa: 70e9 / 2.66, foundation_pa_per_m: k }
}

#[test]
fn beam_on_foundation_tends_to_the_clamped_cantilever_and_its_g_is_irwin_kies() {
    // A stiff foundation clamps the arms at the crack tip: δ/P = 2[a³/(3EI) + a/(κGh)].
    let stiff = beam(1e30);
    let ei = stiff.e_pa * stiff.h_m.powi(3) / 12.0;
    let clamped = 2.0 * (stiff.a_m.powi(3) / (3.0 * ei) + stiff.a_m / (5.0 / 6.0 * stiff.g_pa * stiff.h_m));
    assert!((stiff.compliance_m_per_n_per_m() / clamped - 1.0).abs() < 1e-4);
    let soft = beam(2.0 * 1.4e9);
    // The deflection shape reaches the load line with the compliance's bending part,
    // and is continuous in value and slope at the crack tip.
    let shear = 2.0 * soft.a_m / (5.0 / 6.0 * soft.g_pa * soft.h_m);
    let (w0, _) = soft.arm_deflection(0.0);
    assert!((2.0 * w0 + shear) / soft.compliance_m_per_n_per_m() - 1.0 < 1e-12);
    let (before, after) = (soft.arm_deflection(soft.a_m - 1e-9), soft.arm_deflection(soft.a_m + 1e-9));
    assert!((before.0 / after.0 - 1.0).abs() < 1e-6 && (before.1 / after.1 - 1.0).abs() < 1e-6);
    // Its slope is the derivative of the deflection.
    let (x, dx) = (0.02, 1e-7);
    let numeric = (soft.arm_deflection(x + dx).0 - soft.arm_deflection(x - dx).0) / (2.0 * dx);
    assert!((numeric / soft.arm_deflection(x).1 - 1.0).abs() < 1e-6);
    // G at a load is P²/2·dC/da (Irwin–Kies), the derivative taken numerically.
    let (g, da) = (4000.0, 1e-7);
    let p = soft.load_at_energy_release_rate(g);
    let c = |a: f64| DcbOnFoundation { a_m: a, ..soft }.compliance_m_per_n_per_m();
    let dcda = (c(soft.a_m + da) - c(soft.a_m - da)) / (2.0 * da);
    assert!((0.5 * p * p * dcda / g - 1.0).abs() < 1e-6);
    // The crack length read back from a compliance, and G there.
    let longer = DcbOnFoundation { a_m: 50e-3, ..soft };
    let a = soft.crack_length_at_compliance(longer.compliance_m_per_n_per_m()).unwrap();
    assert!((a / 50e-3 - 1.0).abs() < 1e-9);
    assert!((soft.energy_release_rate(longer.load_at_energy_release_rate(g), a) / g - 1.0).abs() < 1e-9);
}

/// No published DCB worked example with every CBBM input and output tabulated
/// was found in the sources searched (see docs/interlaminar.md). The check is
/// built instead from the published closed forms the method rests on, for
/// the default aluminium arms:
/// - the Timoshenko DCB compliance C(a) = 8a³/(E_f·B·h³) + 12a/(5·B·h·G₁₃)
///   (de Moura, Campilho & Gonçalves, Compos. Sci. Technol. 68 (2008)
///   2224–2230, the compliance equation of the CBBM), with a = a₀ + Δ and
///   Δ Wang & Williams' correction as in ISO 25217:2009;
/// - Irwin–Kies, G = P²/(2B)·dC/da, and, for arms without shear compliance,
///   ISO 25217's corrected beam theory G = 3Pδ/(2B(a + Δ)).
///
/// A specimen that follows C(a) exactly must give back the crack length it was
/// loaded at and those G values (2 % asked; the algebra gives far better).
#[test]
fn cbbm_returns_the_crack_length_and_g_of_a_timoshenko_dcb() {
    let (h, e, g12, a0): (f64, f64, f64, f64) = (3e-3, 70e9, 70e9 / 2.66, 35e-3);
    let compliance = |a: f64, g: f64| 8.0 * a.powi(3) / (e * h.powi(3)) + 12.0 * a / (5.0 * h * g);
    for shear_modulus in [g12, 1e6 * g12] {
        let delta = crack_length_correction(e, e, shear_modulus, h);
        let c0 = compliance(a0 + delta, shear_modulus);
        // Three points along an R-curve: crack lengths 40, 55, 70 mm (plus Δ), loads in N/m.
        let cracks: Vec<f64> = [40e-3, 55e-3, 70e-3].iter().map(|a| a + delta).collect();
        let loads = [9000.0, 7000.0, 5500.0];
        let openings: Vec<f64> = cracks.iter().zip(&loads).map(|(&a, &p)| compliance(a, shear_modulus) * p).collect();
        let r = cbbm_dcb(&loads, &openings, c0, a0, h, ArmModuli::isotropic(e, shear_modulus)).unwrap();
        assert!((r.flexural_modulus_pa / e - 1.0).abs() < 1e-9);
        for k in 0..3 {
            assert!((r.equivalent_crack_m[k] / cracks[k] - 1.0).abs() < 0.02, "a_e {:?}", r.equivalent_crack_m);
            let da = 1e-8;
            let dcda =
                (compliance(cracks[k] + da, shear_modulus) - compliance(cracks[k] - da, shear_modulus)) / (2.0 * da);
            let irwin_kies = 0.5 * loads[k].powi(2) * dcda;
            let gk = r.energy_release_rate_j_m2[k];
            assert!((gk / irwin_kies - 1.0).abs() < 0.02, "G {gk} vs Irwin–Kies {irwin_kies}");
            if shear_modulus > g12 {
                let cbt = 3.0 * loads[k] * openings[k] / (2.0 * cracks[k]);
                assert!((gk / cbt - 1.0).abs() < 0.02, "G {gk} vs corrected beam theory {cbt}");
            }
        }
    }
}

fn property(o: &gepdem::virtual_tests::TestOutcome, key: &str) -> f64 {
    o.properties[key].unwrap_or_else(|| panic!("{key} not reached"))
}

/// The default specimen, stopped at 1.3 mm of opening (to keep CI short; the
/// default run goes much further): past the elastic window (about 1.2 mm,
/// where the crack-tip traction of the estimate reaches 20 % of the layer's
/// peak), so the fit covers all of it. A 2 mm run must
/// use the same density scale and measure the same compliance: the time
/// scale is the estimated initiation opening's, not the run's.
#[test]
fn initial_compliance_matches_the_beam_on_foundation_within_5_percent_whatever_the_run_length() {
    let short = common::run("dcb", &common::parameters(&["dcb_max_opening_mm=1.3"]), 1);
    let c0 = property(&short, "initial_compliance_mm_per_n_per_mm");
    let theory = property(&short, "beam_theory_compliance_mm_per_n_per_mm");
    let window = property(&short, "elastic_window_opening_mm");
    println!(
        "C0 {c0:.4} mm/(N/mm) against {theory:.4} from beam theory ({:+.2} %), window to {window:.3} mm",
        100.0 * (c0 / theory - 1.0)
    );
    assert!(window < 1.3, "the elastic window ({window} mm) must end within the run");
    assert!((c0 / theory - 1.0).abs() < 0.05);
    let long = common::run("dcb", &common::parameters(&["dcb_max_opening_mm=2.0"]), 1);
    assert_eq!(short.stepping.mass_scale, long.stepping.mass_scale);
    let c0_long = property(&long, "initial_compliance_mm_per_n_per_mm");
    assert!((c0_long / c0 - 1.0).abs() < 0.02, "C0 {c0} at 1.3 mm, {c0_long} at 2 mm");
}
