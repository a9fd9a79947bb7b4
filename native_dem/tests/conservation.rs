//! Whole-step checks: a bonded pair without damping conserves energy and
//! angular momentum; momentum is conserved whatever the interactions.

mod common;

use native_dem::dim::{self, Vect};
use native_dem::laws::{BondHistory, BreakRule, SoftBond, SoftBondParams};
use native_dem::{Bonds, ContactModel, Particles, Solver, SolverSettings};

fn params() -> SoftBondParams {
    common::table4(BreakRule::Gamma)
}

fn bonded_pair(dt_fraction_of_period: f64) -> Solver {
    let (ri, rj) = (1.0e-4, 1.3e-4);
    let rho = 1400.0;
    let mut p = Particles::default();
    p.push(Vect::new(0.0, 0.0), ri, dim::particle_mass(rho, ri));
    p.push(Vect::new(ri + rj, 0.0), rj, dim::particle_mass(rho, rj));
    // Stretching, sliding and spinning at once, well inside the elastic range.
    p.velocity[0] = Vect::new(-0.02, 0.01);
    p.velocity[1] = Vect::new(0.03, -0.015);
    p.spin[0] = 50.0;
    p.spin[1] = -80.0;
    let law = SoftBond::new(&params(), ri, rj, ri + rj);
    let reduced = p.mass[0] * p.mass[1] / (p.mass[0] + p.mass[1]);
    let period = 2.0 * std::f64::consts::PI * (reduced / law.normal_stiffness()).sqrt();
    let bonds = Bonds { pair: vec![[0, 1]], law: vec![law], history: vec![BondHistory::default()], dashpot: vec![0.0] };
    let settings = SolverSettings {
        timestep_s: dt_fraction_of_period * period,
        local_damping: 0.0,
        skin_m: 0.3e-4,
        contact: ContactModel { bond: params(), friction: 0.5 },
        max_step_fraction_of_radius: 1.0,
        energy_check_every: 0,
    };
    Solver::new(p, bonds, settings)
}

fn angular_momentum(s: &Solver) -> f64 {
    let p = &s.particles;
    (0..p.len()).map(|i| p.mass[i] * dim::cross(p.position[i], p.velocity[i]) + p.inertia[i] * p.spin[i]).sum()
}

fn momentum(s: &Solver) -> Vect {
    let p = &s.particles;
    (0..p.len()).map(|i| p.velocity[i] * p.mass[i]).sum()
}

#[test]
fn undamped_bonded_pair_conserves_energy_over_1e5_steps() {
    let mut s = bonded_pair(2.0e-4);
    let e0 = s.kinetic_energy() + s.strain_energy();
    let mut worst: f64 = 0.0;
    for step in 0..100_000 {
        s.step().expect("stable");
        if step % 100 == 0 {
            let e = s.kinetic_energy() + s.strain_energy();
            worst = worst.max(((e - e0) / e0).abs());
        }
    }
    assert!(s.strain_energy() > 0.0 && s.bond_history(0).max_edge_stretch < s.bonds.law[0].onset_stretch);
    println!("bonded pair, 1e5 undamped steps: worst relative energy error {worst:.2e}");
    assert!(worst < 1e-6, "relative energy error {worst:e}");
}

#[test]
fn energy_error_shrinks_with_the_square_of_the_timestep() {
    let error_at = |fraction: f64| {
        let mut s = bonded_pair(fraction);
        let e0 = s.kinetic_energy() + s.strain_energy();
        let steps = (0.5 / fraction) as usize;
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            s.step().unwrap();
            worst = worst.max(((s.kinetic_energy() + s.strain_energy() - e0) / e0).abs());
        }
        worst
    };
    let ratio = error_at(4e-3) / error_at(2e-3);
    assert!((3.0..5.0).contains(&ratio), "halving Δt divided the error by {ratio}, not ≈4");
}

#[test]
fn bonded_pair_conserves_momentum_and_angular_momentum() {
    let mut s = bonded_pair(1.0e-3);
    let (p0, l0) = (momentum(&s), angular_momentum(&s));
    for _ in 0..20_000 {
        s.step().unwrap();
    }
    let scale = s.particles.mass[0] * 0.03;
    assert!((momentum(&s) - p0).norm() < 1e-12 * scale);
    let l_scale = l0.abs().max(scale * 1e-4);
    assert!(((angular_momentum(&s) - l0) / l_scale).abs() < 1e-9, "ΔL/L = {:e}", (angular_momentum(&s) - l0) / l_scale);
}

fn stability(s: &Solver) -> native_dem::timestep::Stability {
    let n = s.particles.len();
    native_dem::timestep::stability(
        &s.particles.mass,
        &s.particles.inertia,
        &s.particles.radius,
        &s.bonds.pair,
        &s.bonds.law,
        &vec![(0.0, 0.0); n],
    )
}

#[test]
fn timestep_above_critical_is_reported_as_an_instability() {
    let mut s = bonded_pair(0.0);
    s.settings.timestep_s = 3.0 * stability(&s).critical_timestep_s;
    s.settings.energy_check_every = 10;
    let err = (0..10_000).find_map(|_| s.step().err()).expect("blow-up detected");
    assert!(err.to_string().contains("numerical instability"), "{err}");
}

/// A disc held between two fixed discs by bonds pulled to near their breaking
/// length, spinning at 1 rad/s: the bonds' shear springs now act on long
/// levers. Returns the largest spin seen over 2·10⁴ steps at 0.8 of the
/// translational critical timestep, and whether both bonds survived.
fn stretched_spinning_disc(scale_inertia: bool) -> (f64, bool) {
    let mut params = params();
    params.kratio = 1.0;
    let (r, rho) = (1.0e-4, 1400.0);
    let law = SoftBond::new(&params, r, r, 2.0 * r);
    let pitch = 2.0 * r + 0.9 * law.break_stretch;
    let mut p = Particles::default();
    for k in 0..3 {
        p.push(Vect::new(pitch * k as f64, 0.0), r, dim::particle_mass(rho, r));
    }
    p.prescribed[0] = true;
    p.prescribed[2] = true;
    p.spin[1] = 1.0;
    // Bonded at 2r, and given the history of having been pulled to the pitch.
    let history = BondHistory { max_edge_stretch: 0.9 * law.break_stretch, ..BondHistory::default() };
    let bonds =
        Bonds { pair: vec![[0, 1], [1, 2]], law: vec![law; 2], history: vec![history; 2], dashpot: vec![0.0; 2] };
    let settings = SolverSettings {
        timestep_s: 0.0,
        local_damping: 0.0,
        skin_m: 0.3e-4,
        contact: ContactModel { bond: params, friction: 0.5 },
        max_step_fraction_of_radius: 5.0,
        energy_check_every: 0,
    };
    let mut s = Solver::new(p, bonds, settings);
    let st = stability(&s);
    if scale_inertia {
        for (i, f) in s.particles.inertia.iter_mut().zip(&st.inertia_scale) {
            *i *= f;
        }
    }
    s.settings.timestep_s = 0.8 * st.critical_timestep_s;
    let mut max_spin: f64 = 0.0;
    for _ in 0..20_000 {
        if s.step().is_err() {
            return (f64::INFINITY, false);
        }
        max_spin = max_spin.max(s.particles.spin[1].abs());
    }
    (max_spin, s.bonds.history.iter().all(|h| !h.state.is_broken()))
}

#[test]
fn inertia_scaling_keeps_long_stretched_bonds_stable() {
    let (spin, intact) = stretched_spinning_disc(true);
    assert!(intact && spin <= 1.0 + 1e-6, "scaled: max spin {spin} rad/s, bonds intact {intact}");
    let (spin, intact) = stretched_spinning_disc(false);
    assert!(!intact || spin > 100.0, "unscaled: max spin {spin} rad/s should have blown up");
}
