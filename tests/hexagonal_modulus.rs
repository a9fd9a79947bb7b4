//! The hexagonal packing's tensile modulus against the lattice solution.
//!
//! A triangular lattice with normal and shear bond stiffnesses K_n, K_s (N/m)
//! deforms affinely, which gives (docs/hexagonal-lattice.md)
//!   E = 2√3·K_n·(K_n + K_s) / (3K_n + K_s) / t,   ν = (K_n − K_s)/(3K_n + K_s),
//! with K_n = k_n·A = E_m·m·t for equal discs.

mod common;

fn lattice_modulus_pa(emod_pa: f64, rmul: f64, kratio: f64) -> f64 {
    let kn = emod_pa * rmul;
    let ks = kn / kratio;
    2.0 * 3f64.sqrt() * kn * (kn + ks) / (3.0 * kn + ks)
}

/// (secant modulus corrected to the lattice's own width, Pa; Poisson's ratio at ε = 0.1).
fn measured(emod_mpa: f64, rmul: f64, kratio: f64) -> (f64, f64) {
    let p = common::parameters(&[
        "packing.kind=hexagonal",
        &format!("sb_emod_mpa={emod_mpa}"),
        &format!("sb_rmul={rmul}"),
        &format!("sb_kratio={kratio}"),
        &format!("sb_ref_str_mpa={}", 10.0 * emod_mpa),
        "beta=1",
        "max_strain=0.11",
    ]);
    let outcome = common::run("ut", &p, 1);
    // The secant at ε = 0.1: by then the start-up transient has died out, and the
    // lattice is still linear (geometric stiffening is below 0.2 % there).
    let modulus_mpa = outcome.properties["secant_modulus_mpa"].expect("secant modulus");
    // Stress is force over the nominal width; N rows of a lattice of pitch √3·r fill N·√3·r.
    let r = p.material.rmin_mm;
    let rows = ((p.ut.width_mm - 2.0 * r) / (r * 3f64.sqrt())).floor() + 1.0;
    let lattice_width_mm = rows * r * 3f64.sqrt();
    let poisson = outcome.properties["poisson_ratio"].expect("Poisson's ratio");
    (modulus_mpa * 1e6 * p.ut.width_mm / lattice_width_mm, poisson)
}

#[test]
fn hexagonal_packing_modulus_matches_the_lattice_formula_within_3_percent() {
    for (emod, rmul, kratio) in [(1.0, 1.0, 3.6), (70_000.0, 1.0, 2.0), (1.0, 1.8, 1.0)] {
        let expected = lattice_modulus_pa(emod * 1e6, rmul, kratio);
        let (measured, poisson) = measured(emod, rmul, kratio);
        let error = (measured - expected).abs() / expected;
        let nu = (kratio - 1.0) / (3.0 * kratio + 1.0);
        println!(
            "E_m {emod} MPa, m {rmul}, K {kratio}: E measured {measured:.4e} Pa, lattice {expected:.4e} Pa ({:+.2}%); \
             ν measured {poisson:.4}, lattice {nu:.4}",
            100.0 * (measured - expected) / expected
        );
        assert!(error < 0.03, "E_m {emod}, m {rmul}, K {kratio}: {measured:e} vs {expected:e}");
        assert!((poisson - nu).abs() < 0.03, "ν {poisson} vs lattice {nu}");
    }
}

/// The adherend lattices, within 3 %: bond parameters inverted from
/// each material's E and ν give those back in a virtual tensile test.
#[test]
fn adherend_lattices_reproduce_their_materials_youngs_modulus_and_poisson_ratio() {
    for (name, material) in gepdem::adherend::materials() {
        let bond = material.lattice_bond().unwrap();
        let (e, nu) = measured(bond.emod_pa * 1e-6, bond.rmul, bond.kratio);
        let want = material.youngs_modulus_gpa * 1e9;
        println!(
            "{name}: E {e:.4e} Pa against {want:.4e} ({:+.2} %), ν {nu:.4} against {}",
            100.0 * (e - want) / want,
            material.poisson_ratio
        );
        assert!((e - want).abs() / want < 0.03, "{name}: E {e:e} vs {want:e}");
        assert!((nu - material.poisson_ratio).abs() < 0.03, "{name}: ν {nu} vs {}", material.poisson_ratio);
    }
    assert!(gepdem::adherend::lattice_bond(70e9, 0.34).is_err(), "ν ≥ 1/3 is out of a disc lattice's reach");
}
