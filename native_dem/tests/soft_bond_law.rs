//! The soft-bond law, bond by bond, against its defining equations.

mod common;

use native_dem::laws::{BondHistory, BondResponse, BondState, BreakRule, SoftBond, SoftBondParams};

fn params(rule: BreakRule) -> SoftBondParams {
    common::table4(rule)
}

const RI: f64 = 1.0e-4;
const RJ: f64 = 1.3e-4;

fn bond(rule: BreakRule) -> SoftBond {
    SoftBond::new(&params(rule), RI, RJ, RI + RJ)
}

/// Drives the bond to normal stretch `u` from its current state in `n` equal steps; returns the last response.
fn stretch_to(b: &SoftBond, h: &mut BondHistory, from: f64, to: f64, n: usize) -> BondResponse {
    let mut r = BondResponse::default();
    for k in 1..=n {
        let u = from + (to - from) * k as f64 / n as f64;
        b.update(h, b.rest_length_m + u, 0.0, 0.0, 0.0, &mut r);
    }
    r
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn derived_constants_follow_the_paper() {
    let b = bond(BreakRule::Gamma);
    let kn = 1.0e6 / (RI + RJ);
    assert!(close(b.kn, kn, 1e-15));
    assert!(close(b.ks, kn / 3.6, 1e-15));
    let rbar = 1.8 * RI;
    assert!(close(b.area, 2.0 * rbar, 1e-15));
    assert!(close(b.inertia, 2.0 * rbar.powi(3) / 3.0, 1e-15));
    assert!(close(b.tensile_strength, 1.05e6, 1e-15));
    assert!(close(b.cohesion, 1.05e6 / 0.25, 1e-15));
    assert!(close(b.softening_stiffness(), kn / 100.0, 1e-12));
}

#[test]
fn elastic_normal_force_is_kn_a_times_stretch_in_tension_and_compression() {
    let b = bond(BreakRule::Gamma);
    for u in [-0.3 * b.onset_stretch, 0.2 * b.onset_stretch, 0.99 * b.onset_stretch] {
        let mut h = BondHistory::default();
        let r = stretch_to(&b, &mut h, 0.0, u, 10);
        assert_eq!(h.state, BondState::Intact);
        assert!(close(r.normal_force, b.kn * b.area * u, 1e-12), "u = {u}: {}", r.normal_force);
        assert!(close(r.edge_stress, b.kn * u, 1e-12));
        assert_eq!(r.shear_force, 0.0);
        assert_eq!(r.moment, 0.0);
    }
}

#[test]
fn softening_slope_is_kn_over_zeta() {
    let b = bond(BreakRule::Gamma);
    let mut h = BondHistory::default();
    let u1 = b.onset_stretch * 1.5;
    let u2 = b.onset_stretch * 3.0;
    let f1 = stretch_to(&b, &mut h, 0.0, u1, 50).normal_force;
    assert_eq!(h.state, BondState::Softening);
    let f2 = stretch_to(&b, &mut h, u1, u2, 50).normal_force;
    let slope = (f2 - f1) / (u2 - u1);
    assert!(close(slope, -b.kn * b.area / 100.0, 1e-9), "slope {slope}");
    // The peak force is σ_t·A, reached at u_t = σ_t/k_n.
    let mut fresh = BondHistory::default();
    let peak = stretch_to(&b, &mut fresh, 0.0, b.onset_stretch, 10).normal_force;
    assert!(close(peak, b.tensile_strength * b.area, 1e-12));
}

#[test]
fn softened_bond_unloads_along_its_secant_and_reloads_to_the_envelope() {
    let b = bond(BreakRule::Gamma);
    let mut h = BondHistory::default();
    let u = 2.0 * b.onset_stretch;
    let f = stretch_to(&b, &mut h, 0.0, u, 40).normal_force;
    let half = stretch_to(&b, &mut h, u, 0.5 * u, 40).normal_force;
    assert!(close(half, 0.5 * f, 1e-12), "secant unloading: {half} vs {}", 0.5 * f);
    let back = stretch_to(&b, &mut h, 0.5 * u, u, 40).normal_force;
    assert!(close(back, f, 1e-12));
}

fn breaking_stretch(rule: BreakRule) -> (f64, f64) {
    let b = bond(rule);
    let mut h = BondHistory::default();
    let mut r = BondResponse::default();
    let du = b.onset_stretch * 1e-4;
    let mut u = 0.0;
    let mut last_force = 0.0;
    while !h.state.is_broken() {
        u += du;
        b.update(&mut h, b.rest_length_m + u, 0.0, 0.0, 0.0, &mut r);
        if !h.state.is_broken() {
            last_force = r.normal_force;
        }
        assert!(u < 1e3 * b.onset_stretch, "never broke");
    }
    assert_eq!(h.state, BondState::BrokenTension);
    assert_eq!(r.normal_force, 0.0);
    (u, last_force / (b.area * b.tensile_strength))
}

#[test]
fn reading_a_breaks_once_softened_to_gamma_sigma_t() {
    let b = bond(BreakRule::Gamma);
    let (u, strength_left) = breaking_stretch(BreakRule::Gamma);
    let expected = b.onset_stretch * (1.0 + 100.0 * (1.0 - 0.9));
    assert!(close(u, expected, 1e-3), "broke at {u}, expected {expected}");
    assert!(close(strength_left, 0.9, 1e-3), "last strength {strength_left} σ_t");
}

#[test]
fn reading_b_breaks_once_softened_to_one_minus_gamma_sigma_t() {
    let b = bond(BreakRule::OneMinusGamma);
    let (u, strength_left) = breaking_stretch(BreakRule::OneMinusGamma);
    let expected = b.onset_stretch * (1.0 + 100.0 * 0.9);
    assert!(close(u, expected, 1e-3), "broke at {u}, expected {expected}");
    assert!(close(strength_left, 0.1, 1e-2), "last strength {strength_left} σ_t");
}

#[test]
fn brittle_bond_breaks_at_the_tensile_strength() {
    let mut p = params(BreakRule::Gamma);
    p.softening_factor = 0.0;
    let b = SoftBond::new(&p, RI, RJ, RI + RJ);
    let mut h = BondHistory::default();
    stretch_to(&b, &mut h, 0.0, 0.999 * b.onset_stretch, 10);
    assert_eq!(h.state, BondState::Intact);
    stretch_to(&b, &mut h, 0.999 * b.onset_stretch, 1.001 * b.onset_stretch, 2);
    assert_eq!(h.state, BondState::BrokenTension);
}

/// Holds the normal stress at `sigma` and shears until the bond fails; returns τ at failure.
fn shear_failure_stress(b: &SoftBond, sigma: f64) -> (f64, BondState) {
    let mut h = BondHistory::default();
    let mut r = BondResponse::default();
    let u = sigma / b.kn;
    let ds = b.cohesion / (b.ks * 2e5);
    let mut last_tau = 0.0;
    loop {
        let change = b.update(&mut h, b.rest_length_m + u, ds, 0.0, 0.0, &mut r);
        if h.state.is_broken() {
            return (last_tau, change.unwrap());
        }
        last_tau = r.shear_stress;
    }
}

#[test]
fn shear_strength_is_cohesion_minus_sigma_tan_phi() {
    let b = bond(BreakRule::Gamma);
    let tan = 30f64.to_radians().tan();
    for sigma in [-2.0e6, -0.5e6, 0.0, 0.5e6, 0.9e6] {
        let (tau, state) = shear_failure_stress(&b, sigma);
        assert_eq!(state, BondState::BrokenShear);
        let expected = b.cohesion - sigma * tan;
        assert!(close(tau, expected, 1e-4), "σ = {sigma}: τ_f = {tau}, expected {expected}");
    }
}

#[test]
fn shear_force_is_ks_a_times_shear_displacement() {
    let b = bond(BreakRule::Gamma);
    let mut h = BondHistory::default();
    let mut r = BondResponse::default();
    let s = 1e-7;
    b.update(&mut h, b.rest_length_m, s, 0.0, 0.0, &mut r);
    assert!(close(r.shear_force, -b.ks * b.area * s, 1e-12));
    assert!(close(r.shear_stress, b.ks * s, 1e-12));
}

#[test]
fn moment_transfer_is_kn_i_theta_and_loads_the_edge() {
    let b = bond(BreakRule::Gamma);
    let mut h = BondHistory::default();
    let mut r = BondResponse::default();
    let theta = 0.2 * b.onset_stretch / b.rbar;
    for _ in 0..4 {
        b.update(&mut h, b.rest_length_m, 0.0, 0.25 * theta, 0.0, &mut r);
    }
    assert!(close(r.moment, -b.kn * b.inertia * theta, 1e-12));
    assert!(close(r.edge_stress, b.kn * b.rbar * theta, 1e-12));
    assert_eq!(h.state, BondState::Intact);
    // Bending alone drives the edge past σ_t and starts softening.
    b.update(&mut h, b.rest_length_m, 0.0, 5.0 * theta, 0.0, &mut r);
    assert_eq!(h.state, BondState::Softening);
    assert!(r.edge_stress < b.tensile_strength * (1.0 + 1e-12));
}

#[test]
fn stored_energy_matches_the_work_of_a_linear_spring() {
    let b = bond(BreakRule::Gamma);
    let mut h = BondHistory::default();
    let mut r = BondResponse::default();
    let (u, s, th) = (0.3 * b.onset_stretch, 2e-8, 1e-3);
    b.update(&mut h, b.rest_length_m + u, s, th, 0.0, &mut r);
    let expected = 0.5 * (b.kn * b.area * u * u + b.ks * b.area * s * s + b.kn * b.inertia * th * th);
    assert!(close(b.stored_energy(&h, &r), expected, 1e-12));
}
