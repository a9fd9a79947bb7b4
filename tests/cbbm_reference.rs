//! CBBM against a published reference implementation on that source's own
//! data: D. C. Hartlen's CompliantCrackEquivalenceMethods (MIT), run under GNU
//! Octave with the inputs of its own examples (data/reference/cbbm, provenance
//! in data/README.md). The DCB is de Gracia et al.'s (2015) composite
//! specimen reduced by de Moura et al.'s (2008) CBBM; the ENF is Xavier et
//! al.'s (2014) wood specimen.

use std::path::Path;

use gepdem::reduction::{cbbm, least_squares_slope};

/// (displacement mm, load N, reference a_e mm, reference G N/mm) per row.
fn reference(name: &str) -> Vec<[f64; 4]> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/reference/cbbm").join(name);
    let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).from_path(&path).unwrap();
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            [0, 1, 2, 3].map(|k| r[k].trim().parse::<f64>().unwrap())
        })
        .collect()
}

/// The reference's C0: a straight line of load on displacement through the
/// first `n` rows, in file order, inverted (mm/N).
fn reference_compliance(rows: &[[f64; 4]], n: usize) -> f64 {
    let points: Vec<(f64, f64)> = rows[..n].iter().map(|r| (r[0], r[1])).collect();
    1.0 / least_squares_slope(&points).unwrap()
}

/// Every point with a positive load and opening, and the plateau (mean over
/// the points from the peak on with at least half its load): gepdem's G and
/// a_e against the reference's, largest relative error returned.
fn compare(rows: &[[f64; 4]], reduced: &cbbm::Cbbm, width_mm: f64) -> (f64, f64, f64) {
    let mut worst: f64 = 0.0;
    for (k, r) in rows.iter().enumerate() {
        if !(r[0] > 0.0 && r[1] > 0.0 && r[3] > 1e-3 * 0.1) {
            continue;
        }
        let g = reduced.energy_release_rate_j_m2[k] * 1e-3;
        let a = reduced.equivalent_crack_m[k] * 1e3;
        worst = worst.max((g / r[3] - 1.0).abs()).max((a / r[2] - 1.0).abs());
    }
    let load: Vec<f64> = rows.iter().map(|r| r[1] / (width_mm * 1e-3)).collect();
    let ours = cbbm::plateau(&load, reduced).unwrap().energy_release_rate_n_per_mm;
    let peak_k = load.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
    let theirs: Vec<f64> =
        (peak_k..rows.len()).filter(|&k| load[k] >= 0.5 * load[peak_k]).map(|k| rows[k][3]).collect();
    (worst, ours, theirs.iter().sum::<f64>() / theirs.len() as f64)
}

#[test]
fn dcb_cbbm_matches_the_reference_implementation_within_one_percent() {
    let rows = reference("de_gracia_dcb.csv");
    // The reference example's inputs: h = 1.5 mm, b = 15 mm, E3 = 7 GPa,
    // G13 = 4 GPa, a0 = 40 mm, C0 from the first 20 rows.
    let (h, b, a0) = (1.5e-3, 15e-3, 40e-3);
    let c0_mm_per_n = reference_compliance(&rows, 20);
    let load: Vec<f64> = rows.iter().map(|r| r[1] / b).collect();
    let opening: Vec<f64> = rows.iter().map(|r| r[0] * 1e-3).collect();
    let moduli = cbbm::ArmModuli { longitudinal_pa: None, transverse_pa: Some(7e9), shear_pa: Some(4e9) };
    let reduced = cbbm::cbbm_dcb(&load, &opening, c0_mm_per_n * 1e-3 * b, a0, h, moduli).unwrap();
    // The reference fitted E_f = 77 415.67 MPa from the same C0.
    assert!((reduced.flexural_modulus_pa / 77_415.67e6 - 1.0).abs() < 1e-4, "E_f {:e}", reduced.flexural_modulus_pa);
    let (worst, ours, theirs) = compare(&rows, &reduced, 15.0);
    eprintln!("DCB: worst point {:.2e}, plateau {ours:.5} against {theirs:.5} N/mm", worst);
    assert!(worst < 0.01, "a point's G or a_e is {:.3} % off the reference", 100.0 * worst);
    assert!((ours / theirs - 1.0).abs() < 0.01, "plateau G {ours} N/mm against the reference's {theirs}");
}

fn shear_only(g_pa: f64) -> cbbm::ArmModuli {
    cbbm::ArmModuli { shear_pa: Some(g_pa), ..Default::default() }
}

#[test]
fn enf_cbbm_matches_the_reference_implementation_within_one_percent() {
    let rows = reference("xavier_enf.csv");
    // The reference example's inputs: h = 10 mm, b = 20 mm, L = 115 mm,
    // G13 = 1.12 GPa, a0 = 162 mm, C0 from the first 25 rows.
    let (h, b, half_span, a0) = (10e-3, 20e-3, 115e-3, 162e-3);
    let c0_mm_per_n = reference_compliance(&rows, 25);
    let load: Vec<f64> = rows.iter().map(|r| r[1] / b).collect();
    let deflection: Vec<f64> = rows.iter().map(|r| r[0] * 1e-3).collect();
    let reduced =
        cbbm::cbbm_enf(&load, &deflection, c0_mm_per_n * 1e-3 * b, a0, half_span, h, shear_only(1.12e9)).unwrap();
    let (worst, ours, theirs) = compare(&rows, &reduced, 20.0);
    eprintln!("ENF: worst point {:.2e}, plateau {ours:.5} against {theirs:.5} N/mm", worst);
    assert!(worst < 0.01, "a point's G or a_e is {:.3} % off the reference", 100.0 * worst);
    assert!((ours / theirs - 1.0).abs() < 0.01, "plateau G {ours} N/mm against the reference's {theirs}");
}
