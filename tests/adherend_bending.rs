//! The adherend lattice in bending (joints issue: within 3 %): three-point
//! bending of an aluminium beam, a hexagonal lattice with bonds inverted from
//! E and ν, against Timoshenko beam theory
//!   δ/P = S³/(48·E·I) + S/(4·κ·G·h),  I = h³/12, κ = 5/6, G = E/(2(1+ν)),
//! per unit depth, h the elastic thickness rows·√3·r. Supports and load are separate, unbonded discs touching the
//! beam: a frictionless contact passes no moment, so they are true pins, and
//! the deflection is read at the beam's own mid-span disc, clear of the
//! contact indentation.

use std::collections::BTreeMap;

use gepdem::adherend;
use gepdem::engine::{self, Control, EngineOptions, GroupMotion, Observer, Protocol, Sample};
use gepdem::scene::{ContactMaterial, Scene, SceneBond, SceneParticle};
use gepdem::specimen::joint::{adherend_radius, lattice_envelope};
use native_dem::packing;

struct Probe {
    samples: Vec<(f64, f64)>,
}

impl Observer for Probe {
    fn sample(&mut self, s: &Sample) -> Control {
        // (mid-span height relative to the beam over the supports, force on the load disc):
        // the supports' own contact indentation is not the beam's deflection.
        self.samples.push((s.probe_position_m[1][1] - s.probe_position_m[2][1], s.probe_force_n[0][1]));
        Control::Continue
    }
}

#[test]
fn three_point_bending_of_the_aluminium_lattice_matches_timoshenko_within_3_percent() {
    let material = adherend::material("aluminium").unwrap();
    let bond = material.lattice_bond().unwrap();
    let (span, h, rows) = (30e-3, 2e-3, 8);
    let r = adherend_radius(h, rows);
    let lattice = packing::hexagonal(span + 4.0 * r, lattice_envelope(r, rows), r);
    let mut particles: Vec<SceneParticle> = lattice
        .position
        .iter()
        .map(|p| SceneParticle { position_m: [p.x, p.y], radius_m: r, density_kg_m3: material.density_kg_m3 })
        .collect();
    let bonds = lattice.touching_pairs(1e-6 * r).into_iter().map(|[i, j]| SceneBond { i, j, material: 0 }).collect();
    let nearest = |x: f64, y: f64| {
        (0..particles.len())
            .min_by(|&a, &b| {
                let d = |k: usize| (particles[k].position_m[0] - x).powi(2) + (particles[k].position_m[1] - y).powi(2);
                d(a).total_cmp(&d(b))
            })
            .unwrap() as u32
    };
    let (bottom, top) = (r, lattice.position.iter().map(|p| p.y).fold(0.0, f64::max));
    let left = nearest(2.0 * r, bottom);
    let right = nearest(2.0 * r + span, bottom);
    let (xl, xr) = (particles[left as usize].position_m[0], particles[right as usize].position_m[0]);
    let centre = nearest(0.5 * (xl + xr), top);
    let xc = particles[centre as usize].position_m[0];
    let midspan = nearest(xc, bottom);
    let s = xr - xl;
    // The elastic thickness: rows × row pitch √3·r (see `adherend_radius`).
    let height = rows as f64 * 3f64.sqrt() * r;
    assert!((height - h).abs() < 1e-12 && top - bottom + 2.0 * r > h);
    let beam = particles.len() as u32;
    for (x, y) in [(xl, bottom - 2.0 * r), (xr, bottom - 2.0 * r), (xc, top + 2.0 * r)] {
        particles.push(SceneParticle { position_m: [x, y], radius_m: r, density_kg_m3: material.density_kg_m3 });
    }
    let mut groups = BTreeMap::new();
    groups.insert("supports".to_string(), vec![beam, beam + 1]);
    groups.insert("load".to_string(), vec![beam + 2]);
    groups.insert("midspan".to_string(), vec![midspan]);
    groups.insert("over_supports".to_string(), vec![left.min(right), left.max(right)]);
    let scene = Scene {
        particles,
        bonds,
        bond_materials: vec![bond],
        contact: Some(ContactMaterial { stiffness_from: bond, friction: 0.0 }),
        groups,
    };
    // Quasi-static: the load takes ~30 periods of the first bending mode.
    let c = (material.youngs_modulus_gpa * 1e9 / material.density_kg_m3).sqrt();
    let period = 2.0 * s * s / (std::f64::consts::PI * c * height / 12f64.sqrt());
    let (speed, deflection) = (2e-3, 30.0 * period * 2e-3);
    let dt = 0.8 * gepdem::timestep::stability(&scene, 1.0).critical_timestep_s;
    let steps = (deflection / speed / dt).ceil() as u64;
    // Start on the static deflection shape, so the load disc sets off no wave.
    let shape = |x: f64| {
        let a = (x - xl).clamp(0.0, s);
        let xi = a.min(s - a);
        (3.0 * s * s * xi - 4.0 * xi.powi(3)) / s.powi(3)
    };
    let initial: Vec<[f64; 2]> = scene.particles.iter().map(|p| [0.0, -speed * shape(p.position_m[0])]).collect();
    let protocol = Protocol {
        label: "bending".into(),
        timestep_s: dt,
        mass_scale: 1.0,
        inertia_scale: vec![1.0; scene.particles.len()],
        local_damping: 0.7,
        bond_damping_ratio: 0.0,
        skin_m: 0.3 * r,
        motions: vec![
            GroupMotion { group: "supports".into(), velocity_m_s: [0.0, 0.0] },
            GroupMotion { group: "load".into(), velocity_m_s: [0.0, -speed] },
        ],
        speed_up: None,
        initial_stretch: None,
        initial_velocity_m_s: initial,
        initial_spin_rad_s: Vec::new(),
        turning_freely: Vec::new(),
        probes: vec!["load".into(), "midspan".into(), "over_supports".into()],
        sample_every_steps: (steps / 200).max(1),
        frame_every_steps: None,
        max_steps: steps,
    };
    let mut engine =
        engine::create("native", &EngineOptions { threads: None, workdir: None, mpi_ranks: None }).unwrap();
    let mut probe = Probe { samples: Vec::new() };
    engine.run(&scene, &protocol, &mut probe).unwrap();
    let y0 = probe.samples[0].0;
    // Stiffness: least squares over the second half of the loading.
    let tail = &probe.samples[probe.samples.len() / 2..];
    let pts: Vec<(f64, f64)> = tail.iter().map(|&(y, f)| (y0 - y, f)).collect();
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let slope =
        pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let e = material.youngs_modulus_gpa * 1e9;
    let g = e / (2.0 * (1.0 + material.poisson_ratio));
    let compliance = s.powi(3) / (48.0 * e * height.powi(3) / 12.0) + s / (4.0 * 5.0 / 6.0 * g * height);
    let theory = 1.0 / compliance;
    let error = (slope - theory) / theory;
    println!("3-point bending: span {s:.5} m, h {height:.5} m, {} steps: stiffness {slope:.4e} N/m², Timoshenko {theory:.4e} ({:+.2} %)", steps, 100.0 * error);
    assert!(error.abs() < 0.03, "bending stiffness {slope:e} against {theory:e} ({:+.2} %)", 100.0 * error);
}
