//! Timestep and density scaling, decided once for a scene so that every
//! engine integrates with exactly the same numbers.

use native_dem::dim;
use native_dem::laws::SoftBond;

use crate::config::SolverConfig;
use crate::scene::Scene;

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Stepping {
    pub timestep_s: f64,
    /// Critical timestep of the scaled system (s).
    pub critical_timestep_s: f64,
    pub mass_scale: f64,
    /// True when the user forced a timestep above the critical one.
    pub above_critical: bool,
    /// Largest and mean rotational-inertia factor (see `native_dem::timestep`).
    pub max_inertia_scale: f64,
    pub mean_inertia_scale: f64,
    #[serde(skip)]
    pub inertia_scale: Vec<f64>,
}

/// Stability of `scene` with masses multiplied by `mass_scale`.
pub fn stability(scene: &Scene, mass_scale: f64) -> native_dem::timestep::Stability {
    let mass: Vec<f64> =
        scene.particles.iter().map(|p| dim::particle_mass(p.density_kg_m3, p.radius_m) * mass_scale).collect();
    let inertia: Vec<f64> =
        scene.particles.iter().zip(&mass).map(|(p, &m)| dim::particle_inertia(m, p.radius_m)).collect();
    let radius: Vec<f64> = scene.particles.iter().map(|p| p.radius_m).collect();
    let pairs: Vec<[u32; 2]> = scene.bonds.iter().map(|b| [b.i, b.j]).collect();
    let laws: Vec<SoftBond> = scene
        .bonds
        .iter()
        .map(|b| {
            let (pi, pj) = (&scene.particles[b.i as usize], &scene.particles[b.j as usize]);
            let d =
                ((pi.position_m[0] - pj.position_m[0]).powi(2) + (pi.position_m[1] - pj.position_m[1]).powi(2)).sqrt();
            SoftBond::new(&scene.bond_materials[b.material as usize], pi.radius_m, pj.radius_m, d)
        })
        .collect();
    let self_contact: Vec<(f64, f64)> = scene
        .particles
        .iter()
        .map(|p| match &scene.contact {
            Some(c) => {
                let twin = SoftBond::new(&c.stiffness_from, p.radius_m, p.radius_m, 2.0 * p.radius_m);
                (twin.normal_stiffness() + twin.shear_stiffness(), twin.shear_stiffness())
            }
            None => (0.0, 0.0),
        })
        .collect();
    native_dem::timestep::stability(&mass, &inertia, &radius, &pairs, &laws, &self_contact)
}

/// Estimated P-wave speed of a bonded packing (m/s), from the hexagonal-lattice modulus
/// E = 2√3·K_n(K_n+K_s)/(3K_n+K_s) per unit thickness, K_n ≈ E_m·m·t.
pub fn wave_speed(scene: &Scene) -> f64 {
    let Some(params) = scene.bond_materials.first() else {
        return 0.0;
    };
    let kn = params.emod_pa * params.rmul * dim::THICKNESS_M;
    let ks = kn / params.kratio;
    let modulus = 2.0 * 3f64.sqrt() * kn * (kn + ks) / (3.0 * kn + ks) / dim::THICKNESS_M;
    let volume: f64 = scene.particles.iter().map(|p| dim::particle_volume(p.radius_m)).sum();
    let mass: f64 = scene.particles.iter().map(|p| dim::particle_mass(p.density_kg_m3, p.radius_m)).sum();
    let density = mass / volume.max(f64::MIN_POSITIVE);
    (modulus / density).sqrt()
}

/// Mass scale that slows the scaled wave speed to `loading_speed / mach`, never below 1.
pub fn auto_mass_scale(scene: &Scene, loading_speed_m_s: f64, mach: f64) -> f64 {
    let c = wave_speed(scene);
    ((c * mach / loading_speed_m_s).powi(2)).max(1.0)
}

/// The loading speed over the wave speed of the density-scaled scene.
pub fn measured_mach(scene: &Scene, stepping: &Stepping, loading_speed_m_s: f64) -> f64 {
    loading_speed_m_s / (wave_speed(scene) / stepping.mass_scale.sqrt())
}

/// The loading Mach number `stepping` gives a test loaded at `loading_speed_m_s`:
/// the configured one where the density scale was chosen for it.
pub fn loading_mach(scene: &Scene, solver: &SolverConfig, stepping: &Stepping, loading_speed_m_s: f64) -> f64 {
    if solver.density_scale.value().is_none() && stepping.mass_scale > 1.0 {
        solver.quasi_static_mach
    } else {
        measured_mach(scene, stepping, loading_speed_m_s)
    }
}

pub fn choose(scene: &Scene, solver: &SolverConfig, loading_speed_m_s: f64) -> Stepping {
    let mass_scale = solver
        .density_scale
        .value()
        .unwrap_or_else(|| auto_mass_scale(scene, loading_speed_m_s, solver.quasi_static_mach));
    let stability = stability(scene, mass_scale);
    let critical = stability.critical_timestep_s;
    let timestep_s = solver.timestep_s.value().unwrap_or(solver.timestep_safety * critical);
    let n = stability.inertia_scale.len().max(1) as f64;
    Stepping {
        timestep_s,
        critical_timestep_s: critical,
        mass_scale,
        above_critical: timestep_s > critical,
        max_inertia_scale: stability.inertia_scale.iter().cloned().fold(1.0, f64::max),
        mean_inertia_scale: stability.inertia_scale.iter().sum::<f64>() / n,
        inertia_scale: stability.inertia_scale,
    }
}
