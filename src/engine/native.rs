//! The built-in engine: hands the scene to `native_dem` unchanged.

use native_dem::dim::{self, Vect};
use native_dem::laws::{BondHistory, BondState, SoftBond};
use native_dem::{Bonds, ContactModel, Particles, Solver, SolverSettings};

use super::interface::{Control, Engine, EngineError, EngineOptions, Observer, Protocol};
use super::records::{BondCounts, Frame, RunSummary, Sample};
use crate::scene::Scene;

pub struct NativeEngine {
    /// Threads `--threads` asked for; `None` picks by the scene's size.
    threads: Option<usize>,
    /// Pools by thread count (0: all cores), built when first needed.
    pools: Vec<(usize, rayon::ThreadPool)>,
}

/// From this many particles a run uses every core unless told otherwise;
/// below it the solver's stages stay on one thread anyway, as handing them
/// out would cost more than it saves (docs/performance.md). Results do not
/// depend on the thread count either way.
pub const THREADS_PAY_FROM_PARTICLES: usize = native_dem::PARALLEL_FROM_PARTICLES;

pub fn create(options: &EngineOptions) -> anyhow::Result<Box<dyn Engine>> {
    Ok(Box::new(NativeEngine { threads: options.threads, pools: Vec::new() }))
}

impl NativeEngine {
    /// The pool for a run on `scene`: the asked-for thread count, else all
    /// cores where threads pay and one thread below that.
    fn pool_for(&mut self, scene: &Scene) -> Result<&rayon::ThreadPool, EngineError> {
        let threads = self.threads.unwrap_or(if scene.particles.len() < THREADS_PAY_FROM_PARTICLES { 1 } else { 0 });
        if !self.pools.iter().any(|(n, _)| *n == threads) {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| {
                EngineError::Failed { engine: "native".into(), message: format!("cannot start {threads} threads: {e}") }
            })?;
            self.pools.push((threads, pool));
        }
        Ok(&self.pools.iter().find(|(n, _)| *n == threads).expect("just built").1)
    }
}

const ENERGY_CHECK_EVERY_STEPS: u64 = 50;

pub fn build_solver(scene: &Scene, protocol: &Protocol) -> Result<Solver, EngineError> {
    let failed = |message: String| EngineError::Failed { engine: "native".into(), message };
    let mut particles = Particles::default();
    for p in &scene.particles {
        let mass = dim::particle_mass(p.density_kg_m3, p.radius_m) * protocol.mass_scale;
        particles.push(Vect::new(p.position_m[0], p.position_m[1]), p.radius_m, mass);
    }
    if protocol.inertia_scale.len() == particles.len() {
        for (inertia, scale) in particles.inertia.iter_mut().zip(&protocol.inertia_scale) {
            *inertia *= scale;
        }
    } else if !protocol.inertia_scale.is_empty() {
        return Err(failed(format!(
            "the protocol scales {} rotational inertias for {} particles",
            protocol.inertia_scale.len(),
            particles.len()
        )));
    }
    let mut bonds = Bonds::default();
    for b in &scene.bonds {
        let (i, j) = (b.i as usize, b.j as usize);
        let params = scene
            .bond_materials
            .get(b.material as usize)
            .ok_or_else(|| failed(format!("bond {}-{} refers to missing bond material {}", b.i, b.j, b.material)))?;
        if let Some(message) = params.extensions_error() {
            return Err(failed(message));
        }
        let distance = (particles.position[j] - particles.position[i]).norm();
        let law = SoftBond::new(params, particles.radius[i], particles.radius[j], distance);
        let reduced_mass = particles.mass[i] * particles.mass[j] / (particles.mass[i] + particles.mass[j]);
        bonds.pair.push([b.i, b.j]);
        // The dashpot is sized on the paper's k_n·A, so the extensions leave damping as it was.
        bonds.dashpot.push(2.0 * protocol.bond_damping_ratio * (reduced_mass * law.linear_normal_stiffness()).sqrt());
        bonds.law.push(law);
        bonds.history.push(BondHistory::default());
    }
    for (i, p) in scene.particles.iter().enumerate() {
        let v = protocol.initial_velocity(i, p.position_m);
        particles.velocity[i] = Vect::new(v[0], v[1]);
        particles.spin[i] = protocol.initial_spin(i);
    }
    for motion in &protocol.motions {
        for &i in scene.group(&motion.group) {
            particles.prescribed[i as usize] = true;
        }
    }
    for group in &protocol.turning_freely {
        for &i in scene.group(group) {
            particles.turns_freely[i as usize] = true;
        }
    }
    impose_motions(&mut particles, scene, protocol, 1.0);
    let contact = scene.contact.ok_or_else(|| failed("the scene has no contact material".into()))?;
    let settings = SolverSettings {
        timestep_s: protocol.timestep_s,
        local_damping: protocol.local_damping,
        skin_m: protocol.skin_m,
        contact: ContactModel { bond: contact.stiffness_from, friction: contact.friction },
        max_step_fraction_of_radius: native_dem::MAX_TRAVEL_RADII_PER_STEP,
        energy_check_every: ENERGY_CHECK_EVERY_STEPS,
    };
    Ok(Solver::new(particles, bonds, settings))
}

/// Prescribed particles move at their group's velocity times the protocol's speed multiple.
fn impose_motions(particles: &mut Particles, scene: &Scene, protocol: &Protocol, speed_factor: f64) {
    for motion in &protocol.motions {
        let v = Vect::new(motion.velocity_m_s[0], motion.velocity_m_s[1]) * speed_factor;
        for &i in scene.group(&motion.group) {
            particles.velocity[i as usize] = v;
        }
    }
}

fn sample_of(solver: &Solver, scene: &Scene, protocol: &Protocol, time_s: f64) -> Sample {
    let p = &solver.particles;
    let mut probe_force_n = Vec::with_capacity(protocol.probes.len());
    let mut probe_position_m = Vec::with_capacity(protocol.probes.len());
    for name in &protocol.probes {
        let members = scene.group(name);
        let mut f = Vect::zeros();
        let mut x = Vect::zeros();
        for &i in members {
            f += p.force[i as usize];
            x += p.position[i as usize];
        }
        x /= members.len().max(1) as f64;
        probe_force_n.push([f.x, f.y]);
        probe_position_m.push([x.x, x.y]);
    }
    let mut bonds = BondCounts::default();
    for h in &solver.bonds.history {
        match h.state {
            BondState::Intact => bonds.intact += 1,
            BondState::Softening => bonds.softening += 1,
            BondState::BrokenTension => bonds.broken_tension += 1,
            BondState::BrokenShear => bonds.broken_shear += 1,
        }
    }
    Sample {
        step: solver.step_count(),
        time_s,
        probe_force_n,
        probe_position_m,
        kinetic_energy_j: solver.kinetic_energy(),
        strain_energy_j: solver.strain_energy(),
        bonds,
    }
}

pub fn frame_of(solver: &Solver, scene: &Scene, time_s: f64) -> Frame {
    let p = &solver.particles;
    let b = &solver.bonds;
    let mut bonded = vec![0u32; p.len()];
    let mut broken = vec![0u32; p.len()];
    for (pair, h) in b.pair.iter().zip(&b.history) {
        for &a in pair {
            bonded[a as usize] += 1;
            broken[a as usize] += h.state.is_broken() as u32;
        }
    }
    Frame {
        step: solver.step_count(),
        time_s,
        position_m: p.position.iter().map(|v| [v.x, v.y]).collect(),
        radius_m: p.radius.clone(),
        velocity_m_s: p.velocity.iter().map(|v| [v.x, v.y]).collect(),
        force_n: p.force.iter().map(|v| [v.x, v.y]).collect(),
        group: scene.group_codes(),
        damage: bonded.iter().zip(&broken).map(|(&n, &k)| if n == 0 { 0.0 } else { k as f64 / n as f64 }).collect(),
        bond_pair: b.pair.clone(),
        bond_state: b.history.iter().map(|h| h.state.frame_code()).collect(),
        bond_normal_stress_pa: (0..b.len()).map(|k| solver.bond_response(k).edge_stress).collect(),
    }
}

impl Engine for NativeEngine {
    fn name(&self) -> &'static str {
        "native"
    }

    fn run(
        &mut self,
        scene: &Scene,
        protocol: &Protocol,
        observer: &mut dyn Observer,
    ) -> Result<RunSummary, EngineError> {
        // The whole loop runs on a pool thread: a caller outside the pool would
        // pay two context switches per parallel stage.
        self.pool_for(scene)?.install(|| {
            let mut solver = build_solver(scene, protocol)?;
            let mut summary = RunSummary::default();
            if protocol.frame_every_steps.is_some() {
                observer.frame(&frame_of(&solver, scene, 0.0)).map_err(EngineError::Observer)?;
            }
            let sample_every = protocol.sample_every_steps.max(1);
            for step in 1..=protocol.max_steps {
                if protocol.speed_up.is_some_and(|s| step > s.from_step && step <= s.to_step) {
                    impose_motions(&mut solver.particles, scene, protocol, protocol.speed_factor(step));
                }
                solver.step().map_err(|e| EngineError::Unstable { engine: "native".into(), message: e.to_string() })?;
                let time_s = step as f64 * protocol.timestep_s;
                if let Some(every) = protocol.frame_every_steps {
                    if step % every.max(1) == 0 {
                        observer.frame(&frame_of(&solver, scene, time_s)).map_err(EngineError::Observer)?;
                    }
                }
                if step % sample_every == 0 {
                    for event in solver.take_events() {
                        let first = match event.state {
                            BondState::Softening => &mut summary.first_softening_step,
                            _ => &mut summary.first_break_step,
                        };
                        first.get_or_insert(event.step);
                    }
                    if let Control::Stop = observer.sample(&sample_of(&solver, scene, protocol, time_s)) {
                        break;
                    }
                }
            }
            summary.steps = solver.step_count();
            summary.simulated_time_s = summary.steps as f64 * protocol.timestep_s;
            summary.neighbour_rebuilds = solver.neighbour_rebuilds();
            summary.time_by_stage = Some(solver.time_by_stage());
            // The state the run ended in is always a frame.
            if let Some(every) = protocol.frame_every_steps {
                if summary.steps % every.max(1) != 0 {
                    observer
                        .frame(&frame_of(&solver, scene, summary.simulated_time_s))
                        .map_err(EngineError::Observer)?;
                }
            }
            Ok(summary)
        })
    }
}
