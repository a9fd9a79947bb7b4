//! The LIGGGHTS worker: opens libliggghts on the parent's input, computes the
//! soft bonds in the `fix external` callback with native_dem's law, runs the
//! protocol in chunks and reports samples and frames.
//!
//! One time step on LIGGGHTS, and where the native solver's stages fall:
//! `fix nve/sphere` half kick and drift (native: kick_and_drift) → neighbour
//! check → `pair_style gran` (bonded pairs filtered out): LIGGGHTS's contacts of never-bonded
//! pairs → post_force: this file's callback adds every bond (native:
//! bond_law), the contacts of broken bonds (contact_law), applies local
//! damping and the rotational-inertia scale → `fix nve/sphere` half kick.

use std::ffi::{c_char, c_int, c_void, CString};
use std::io::{BufRead, Write};
use std::path::Path;

use anyhow::{bail, Context};
use native_dem::bond_batch::BondBatch;
use native_dem::dim::{self, Vect};
use native_dem::laws::void_growth_bond::StrainFit;
use native_dem::laws::{BondHistory, BondResponse, BondState, LinearContact, SoftBond};
use native_dem::{locally_damped, ContactModel};

use crate::records::{BondCounts, Frame, RunSummary, Sample, WorkerMessage as Message};
use crate::wire::Job;

/// The atom arrays the C++ trampoline passes (GepdemAtoms in gepdem_liggghts.cpp).
#[repr(C)]
struct Atoms {
    nlocal: c_int,
    tag: *const c_int,
    x: *mut *mut f64,
    v: *mut *mut f64,
    f: *mut *mut f64,
    omega: *mut *mut f64,
    torque: *mut *mut f64,
    radius: *const f64,
    rmass: *const f64,
    setup: c_int,
    step: i64,
}

type PostForce = extern "C" fn(*mut c_void, *const Atoms);

// LIGGGHTS 3.8's C API (library.h: the old LAMMPS one) and the shim. Eight
// functions of a frozen API: declared by hand rather than through bindgen.
unsafe extern "C" {
    fn lammps_open_no_mpi(argc: c_int, argv: *mut *mut c_char, handle: *mut *mut c_void);
    fn lammps_close(handle: *mut c_void);
    fn lammps_file(handle: *mut c_void, path: *const c_char);
    fn lammps_command(handle: *mut c_void, command: *const c_char) -> *mut c_char;
    fn lammps_get_natoms(handle: *mut c_void) -> c_int;
    fn lammps_gather_atoms(handle: *mut c_void, name: *const c_char, kind: c_int, count: c_int, data: *mut c_void);
    fn lammps_scatter_atoms(handle: *mut c_void, name: *const c_char, kind: c_int, count: c_int, data: *mut c_void);
    fn gepdem_liggghts_register(handle: *mut c_void);
    fn gepdem_liggghts_set_bonded(pairs: *const c_int, n: c_int);
    fn gepdem_liggghts_attach(
        handle: *mut c_void,
        fix_id: *const c_char,
        callback: PostForce,
        ctx: *mut c_void,
    ) -> c_int;
    fn gepdem_liggghts_ranks(handle: *mut c_void) -> c_int;
    fn MPI_Finalize() -> c_int;
}

/// `lammps_gather_atoms` type code of doubles.
const DOUBLES: c_int = 1;

struct Liggghts {
    handle: *mut c_void,
}

impl Liggghts {
    fn open(log: &Path) -> Liggghts {
        let words = ["gepdem-liggghts-worker", "-log", &log.to_string_lossy(), "-screen", "none"].map(String::from);
        let args: Vec<CString> = words.iter().map(|a| CString::new(a.as_str()).unwrap_or_default()).collect();
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr() as *mut c_char).collect();
        let mut handle = std::ptr::null_mut();
        unsafe {
            lammps_open_no_mpi(argv.len() as c_int, argv.as_mut_ptr(), &mut handle);
            gepdem_liggghts_register(handle);
        }
        Liggghts { handle }
    }

    fn command(&self, command: &str) -> anyhow::Result<()> {
        let c = CString::new(command).context("a LIGGGHTS command with a NUL byte")?;
        unsafe { lammps_command(self.handle, c.as_ptr()) };
        Ok(())
    }

    fn gather(&self, name: &str, count: usize, n: usize) -> Vec<f64> {
        let mut out = vec![0.0; n * count];
        let c = CString::new(name).unwrap_or_default();
        unsafe {
            lammps_gather_atoms(self.handle, c.as_ptr(), DOUBLES, count as c_int, out.as_mut_ptr() as *mut c_void)
        };
        out
    }

    fn scatter(&self, name: &str, count: usize, mut data: Vec<f64>) {
        let c = CString::new(name).unwrap_or_default();
        unsafe {
            lammps_scatter_atoms(self.handle, c.as_ptr(), DOUBLES, count as c_int, data.as_mut_ptr() as *mut c_void)
        };
    }
}

impl Drop for Liggghts {
    fn drop(&mut self) {
        // lammps_open_no_mpi initialised MPI; LIGGGHTS's close does not finalise it.
        unsafe {
            lammps_close(self.handle);
            MPI_Finalize();
        }
    }
}

/// Everything the callback keeps between steps, indexed by scene particle
/// (atom tag − 1) and scene bond: bond history lives with the bond's
/// identity, never with a neighbour-list slot.
struct Bonds {
    job: Job,
    /// The intact bonds' stage, as the native solver runs it, and their laws.
    batch: BondBatch,
    contact: Vec<LinearContact>,
    history: Vec<BondHistory>,
    /// Each bond's rest vector, kept only when some bond's law reads the
    /// dilatation around it (native's `rest_vectors`).
    rest_vectors: Vec<Vect>,
    /// Shear displacement and stored energy of each broken bond's contact.
    contact_shear: Vec<f64>,
    contact_energy: Vec<f64>,
    /// Local index of each scene particle, refreshed every call.
    local: Vec<usize>,
    /// Each scene particle's position, velocity and spin as the bonds read
    /// them this step: gathered once from LIGGGHTS's arrays, whose rows the
    /// bond loop would otherwise chase twice per bond end.
    scene_x: Vec<Vect>,
    scene_v: Vec<Vect>,
    scene_spin: Vec<f64>,
    /// Each disc's J − 1 at this step, when some bond's law reads it.
    dilatation: Vec<f64>,
    /// The bonds' kicks this step, summed per scene particle.
    bond_force: Vec<Vect>,
    bond_torque: Vec<f64>,
    /// The broken bonds, in bond order: their contacts run after every intact
    /// bond, from the step after the break on, as natively.
    broken: Vec<usize>,
    /// Interaction force and torque of the last step, before damping (what native reports).
    force: Vec<[f64; 2]>,
    torque: Vec<f64>,
    /// What the integrator got at the last step (damped, inertia-scaled): replayed on setups.
    drive_force: Vec<[f64; 2]>,
    drive_torque: Vec<f64>,
    /// A turning pin's drive torque of the last step: the first half kick of the next.
    pin_torque: Vec<f64>,
    /// Prescribed particles' positions advanced step by step as the native solver
    /// does (x += v·Δt); fix move's x₀ + v·t differs in the last bit.
    prescribed_x: Vec<Vect>,
    initialised: bool,
    first_softening_step: Option<u64>,
    first_break_step: Option<u64>,
    error: Option<String>,
}

impl Bonds {
    fn new(job: Job) -> anyhow::Result<Bonds> {
        let n = job.particles.len();
        let contact_model = ContactModel { bond: job.contact_stiffness_from, friction: job.contact_friction };
        let mut law = Vec::with_capacity(job.bonds.len());
        let mut contact = Vec::with_capacity(job.bonds.len());
        for b in &job.bonds {
            let (pi, pj) = (
                job.particles.get(b.i as usize).context("a bond names a missing particle")?,
                job.particles.get(b.j as usize).context("a bond names a missing particle")?,
            );
            let params = job
                .bond_materials
                .get(b.material as usize)
                .with_context(|| format!("bond {}-{} refers to missing bond material {}", b.i, b.j, b.material))?;
            if let Some(message) = params.extensions_error() {
                bail!("{message}");
            }
            // As the native engine builds its bonds: rest length from the scene positions.
            let distance = (Vect::from(pj.position_m) - Vect::from(pi.position_m)).norm();
            law.push(SoftBond::new(params, pi.radius_m, pj.radius_m, distance));
            contact.push(contact_model.between(pi.radius_m, pj.radius_m));
        }
        let m = job.bonds.len();
        let rest_vectors = if law.iter().any(|b| b.needs_dilatation()) {
            let x = |i: u32| Vect::from(job.particles[i as usize].position_m);
            job.bonds.iter().map(|b| x(b.j) - x(b.i)).collect()
        } else {
            Vec::new()
        };
        let pairs = job.bonds.iter().map(|b| [b.i, b.j]).collect();
        let dashpots: Vec<f64> = job.bonds.iter().map(|b| b.dashpot).collect();
        Ok(Bonds {
            rest_vectors,
            batch: BondBatch::new(pairs, law, &dashpots),
            contact,
            history: vec![BondHistory::default(); m],
            contact_shear: vec![0.0; m],
            contact_energy: vec![0.0; m],
            local: vec![usize::MAX; n],
            scene_x: vec![Vect::zeros(); n],
            scene_v: vec![Vect::zeros(); n],
            scene_spin: vec![0.0; n],
            dilatation: Vec::new(),
            bond_force: vec![Vect::zeros(); n],
            bond_torque: vec![0.0; n],
            broken: Vec::new(),
            force: vec![[0.0; 2]; n],
            torque: vec![0.0; n],
            drive_force: vec![[0.0; 2]; n],
            drive_torque: vec![0.0; n],
            pin_torque: vec![0.0; n],
            prescribed_x: job.particles.iter().map(|p| Vect::from(p.position_m)).collect(),
            initialised: false,
            first_softening_step: None,
            first_break_step: None,
            error: None,
            job,
        })
    }

    /// Each scene particle's J − 1 fitted to its intact bonds, summed in bond
    /// order as native's incidence lists do; empty when no bond reads it.
    fn dilatation_at(&self, position: impl Fn(usize) -> Vect) -> Vec<f64> {
        if self.rest_vectors.is_empty() {
            return Vec::new();
        }
        let mut fits = vec![StrainFit::default(); self.job.particles.len()];
        for (k, b) in self.job.bonds.iter().enumerate() {
            if !self.history[k].state.is_broken() {
                let d = position(b.j as usize) - position(b.i as usize);
                fits[b.i as usize].add(d, self.rest_vectors[k]);
                fits[b.j as usize].add(d, self.rest_vectors[k]);
            }
        }
        fits.iter().map(StrainFit::dilatation).collect()
    }

    /// The native solver's `PairKinematics` of the pair (i, j), on this step's
    /// gathered state: for the broken bonds' contacts.
    #[inline(always)]
    fn kinematics(&self, i: usize, j: usize, lever_fraction: f64) -> PairMotion {
        let d = self.scene_x[j] - self.scene_x[i];
        let distance = d.norm();
        let normal = d / distance;
        let tangent = dim::perp(normal);
        let lever_i = lever_fraction * distance;
        let lever_j = distance - lever_i;
        let relative = self.scene_v[j] - self.scene_v[i];
        let slip = relative.dot(&tangent) - (self.scene_spin[i] * lever_i + self.scene_spin[j] * lever_j);
        PairMotion { distance, normal, tangent, lever_i, lever_j, slip }
    }

    /// What bond k carries after the last step (zero once broken). As
    /// natively (`Solver::bond_response`), its law is evaluated again at the
    /// positions that step's forces were taken at, on a copy of its history
    /// with no further increment: the numbers the step had.
    fn bond_response(&self, k: usize) -> BondResponse {
        let b = &self.job.bonds[k];
        let (i, j) = (b.i as usize, b.j as usize);
        let distance = (self.scene_x[j] - self.scene_x[i]).norm();
        let around = if self.dilatation.is_empty() { 0.0 } else { 0.5 * (self.dilatation[i] + self.dilatation[j]) };
        let (mut history, mut response) = (self.history[k], BondResponse::default());
        self.batch.laws()[k].update(&mut history, distance, 0.0, 0.0, around, &mut response);
        response
    }

    /// Elastic energy in the bonds and the broken bonds' contacts after the
    /// last step (J), summed in bond order.
    fn strain_energy(&self) -> f64 {
        let mut energy = 0.0;
        for (k, law) in self.batch.laws().iter().enumerate() {
            energy += if self.history[k].state.is_broken() {
                self.contact_energy[k]
            } else {
                law.stored_energy(&self.history[k], &self.bond_response(k))
            };
        }
        energy
    }

    /// The callback body. `a` is valid for the duration of the call (LIGGGHTS's arrays).
    unsafe fn post_force(&mut self, a: &Atoms) {
        let n = self.job.particles.len();
        if a.nlocal as usize != n {
            self.error = Some(format!("LIGGGHTS holds {} atoms, the scene {n} (atoms lost?)", a.nlocal));
            return;
        }
        let row = |p: *mut *mut f64, i: usize| *p.add(i);
        for l in 0..n {
            let tag = *a.tag.add(l);
            match usize::try_from(tag - 1).ok().filter(|&k| k < n) {
                Some(k) => self.local[k] = l,
                None => {
                    self.error = Some(format!("atom tag {tag} is not a scene particle"));
                    return;
                }
            }
        }
        let setup = a.setup != 0;
        if setup && self.initialised {
            // LIGGGHTS recomputes forces when each run chunk starts; no time has
            // passed, and the native solver computes nothing there: replay the
            // last step's forces, damped as they were.
            for k in 0..n {
                let l = self.local[k];
                let (f, t) = (row(a.f, l), row(a.torque, l));
                *f = self.drive_force[k][0];
                *f.add(1) = self.drive_force[k][1];
                *t.add(2) = self.drive_torque[k];
            }
            return;
        }
        // On the first setup the increments are zero, as in the native solver's first evaluation.
        let dt = if setup { 0.0 } else { self.job.timestep_s };
        let step = a.step;
        let particles = &self.job.particles;
        if !setup {
            let speed = self.job.speed_up.map_or(1.0, |s| s.factor_at(step.max(0) as u64));
            for k in 0..n {
                if !particles[k].prescribed {
                    continue;
                }
                let x = row(a.x, self.local[k]);
                // The speed-up's velocity as the native engine computes it, for
                // the bonds' relative velocities here and the drift below.
                let velocity = Vect::from(particles[k].velocity_m_s) * speed;
                let v = row(a.v, self.local[k]);
                *v = velocity.x;
                *v.add(1) = velocity.y;
                self.prescribed_x[k] += velocity * dt;
                *x = self.prescribed_x[k].x;
                *x.add(1) = self.prescribed_x[k].y;
                // A turning pin's first half kick (fix move leaves its spin alone).
                if particles[k].turns_freely {
                    *row(a.omega, self.local[k]).add(2) += self.pin_torque[k] * (0.5 * dt / particles[k].inertia_kg_m2);
                }
            }
        }
        for k in 0..n {
            let l = self.local[k];
            let (x, v) = (row(a.x, l), row(a.v, l));
            self.scene_x[k] = Vect::new(*x, *x.add(1));
            self.scene_v[k] = Vect::new(*v, *v.add(1));
            self.scene_spin[k] = *row(a.omega, l).add(2);
        }
        self.dilatation = self.dilatation_at(|k| self.scene_x[k]);
        self.bond_force.fill(Vect::zeros());
        self.bond_torque.fill(0.0);
        let newly_broken = self.broken.len();
        // Bonds in scene order, so each particle sums its bonds in the order the
        // native solver's incidence lists do; broken bonds' contacts after all bonds.
        let label = step.max(0) as u64;
        let (bonds, kicks) = (&self.job.bonds, (&mut self.bond_force, &mut self.bond_torque));
        let (first_softening, first_break) = (&mut self.first_softening_step, &mut self.first_break_step);
        let (broken, contact_shear) = (&mut self.broken, &mut self.contact_shear);
        let state = (&self.scene_x[..], &self.scene_v[..], &self.scene_spin[..]);
        self.batch.step(state, &self.dilatation, &mut self.history, dt, |bond| {
            if bond.after.is_broken() {
                first_break.get_or_insert(label);
                contact_shear[bond.bond] = 0.0;
                broken.push(bond.bond);
                return;
            }
            if bond.after == BondState::Softening && bond.before != bond.after {
                first_softening.get_or_insert(label);
            }
            let b = &bonds[bond.bond];
            add_kick(
                (&mut *kicks.0, &mut *kicks.1),
                (b.i as usize, b.j as usize),
                bond.on_j,
                (bond.torque_i, bond.torque_j),
            );
        });
        for at in 0..newly_broken {
            let k = self.broken[at];
            let b = &self.job.bonds[k];
            let (i, j) = (b.i as usize, b.j as usize);
            let kin = self.kinematics(i, j, self.contact[k].lever_i);
            let overlap = particles[i].radius_m + particles[j].radius_m - kin.distance;
            let r = self.contact[k].update(overlap, &mut self.contact_shear[k], kin.slip * dt);
            self.contact_energy[k] = self.contact[k].stored_energy(r.overlap, r.shear_force);
            let on_j = kin.normal * r.normal_force + kin.tangent * r.shear_force;
            let torques = (-kin.lever_i * r.shear_force, -kin.lever_j * r.shear_force);
            add_kick((&mut self.bond_force, &mut self.bond_torque), (i, j), on_j, torques);
        }
        if self.broken.len() > newly_broken {
            self.broken.sort_unstable();
        }
        let alpha = self.job.local_damping;
        for k in 0..n {
            let l = self.local[k];
            let (f, tq, v) = (row(a.f, l), row(a.torque, l), row(a.v, l));
            // LIGGGHTS's own contacts (never-bonded pairs) are already in f and torque.
            let total = [self.bond_force[k].x + *f, self.bond_force[k].y + *f.add(1)];
            let total_torque = self.bond_torque[k] + *tq.add(2);
            self.force[k] = total;
            self.torque[k] = total_torque;
            let p = &particles[k];
            let drive =
                if p.prescribed { total } else { [0usize, 1].map(|d| locally_damped(total[d], alpha, *v.add(d))) };
            let w = self.scene_spin[k];
            let drive_torque = locally_damped(total_torque, alpha, w);
            if p.prescribed && p.turns_freely {
                // The pin's second half kick, here: LIGGGHTS does not integrate it.
                if !setup {
                    *row(a.omega, l).add(2) += drive_torque * (0.5 * dt / p.inertia_kg_m2);
                }
                self.pin_torque[k] = drive_torque;
            }
            // fix nve/sphere turns a 2-D disc with ½·m·r²; the native inertia may be scaled.
            let liggghts_inertia = 0.5 * p.mass_kg * p.radius_m * p.radius_m;
            let scaled_torque = drive_torque * (liggghts_inertia / p.inertia_kg_m2);
            *f = drive[0];
            *f.add(1) = drive[1];
            *tq.add(2) = scaled_torque;
            self.drive_force[k] = drive;
            self.drive_torque[k] = scaled_torque;
        }
        self.initialised = true;
    }
}

extern "C" fn post_force(ctx: *mut c_void, atoms: *const Atoms) {
    // A panic must not unwind into C++: record it and let the driver stop.
    let bonds = unsafe { &mut *(ctx as *mut Bonds) };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe { bonds.post_force(&*atoms) }));
    if result.is_err() && bonds.error.is_none() {
        bonds.error = Some("the bond callback panicked".into());
    }
}

/// A bond's kick on j (−on_j on i) and its torques on i and j, summed in the
/// order the native solver sums them.
fn add_kick((force, torque): (&mut [Vect], &mut [f64]), (i, j): (usize, usize), on_j: Vect, (ti, tj): (f64, f64)) {
    force[j] += on_j;
    force[i] -= on_j;
    torque[i] += ti;
    torque[j] += tj;
}

/// How a pair moves this step, as the native solver's `PairKinematics` has it.
struct PairMotion {
    distance: f64,
    normal: Vect,
    tangent: Vect,
    lever_i: f64,
    lever_j: f64,
    slip: f64,
}

/// Every atom's state, ordered by tag (= scene index + 1).
struct State {
    x: Vec<f64>,
    v: Vec<f64>,
    omega: Vec<f64>,
}

impl State {
    fn gather(lig: &Liggghts, n: usize) -> State {
        State { x: lig.gather("x", 3, n), v: lig.gather("v", 3, n), omega: lig.gather("omega", 3, n) }
    }
    fn x(&self, i: usize) -> [f64; 2] {
        [self.x[3 * i], self.x[3 * i + 1]]
    }
    fn v(&self, i: usize) -> [f64; 2] {
        [self.v[3 * i], self.v[3 * i + 1]]
    }
    fn spin(&self, i: usize) -> f64 {
        self.omega[3 * i + 2]
    }
}

fn deliver(message: &Message) -> anyhow::Result<bool> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer(&mut out, message)?;
    out.write_all(b"\n")?;
    out.flush()?;
    if !matches!(message, Message::Sample(_)) {
        return Ok(true);
    }
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line)?;
    Ok(line.trim() == "continue")
}

pub fn run(job_path: &Path) -> anyhow::Result<()> {
    let job: Job =
        serde_json::from_slice(&std::fs::read(job_path).with_context(|| format!("reading {}", job_path.display()))?)
            .context("malformed LIGGGHTS job")?;
    std::env::set_current_dir(&job.workdir).with_context(|| format!("cannot enter {}", job.workdir.display()))?;
    let n = job.particles.len();
    let lig = Liggghts::open(&job.workdir.join("log.liggghts"));
    if unsafe { gepdem_liggghts_ranks(lig.handle) } != 1 {
        bail!("the LIGGGHTS engine is serial-only; run it without mpirun");
    }
    let pairs: Vec<c_int> = job.bonds.iter().flat_map(|b| [b.i as c_int + 1, b.j as c_int + 1]).collect();
    unsafe { gepdem_liggghts_set_bonded(pairs.as_ptr(), job.bonds.len() as c_int) };
    let input = CString::new(job.workdir.join(&job.input).to_string_lossy().as_bytes())?;
    unsafe { lammps_file(lig.handle, input.as_ptr()) };
    let natoms = unsafe { lammps_get_natoms(lig.handle) } as usize;
    if natoms != n {
        bail!("LIGGGHTS holds {natoms} atoms, the scene {n}");
    }
    // Masses and initial motion bit for bit (the data file only satisfies read_data).
    lig.scatter("rmass", 1, job.particles.iter().map(|p| p.mass_kg).collect());
    lig.scatter("v", 3, job.particles.iter().flat_map(|p| [p.velocity_m_s[0], p.velocity_m_s[1], 0.0]).collect());
    lig.scatter("omega", 3, job.particles.iter().flat_map(|p| [0.0, 0.0, p.spin_rad_s]).collect());
    let bond_fix = CString::new(job.bond_fix.as_str())?;
    let mut bonds = Box::new(Bonds::new(job)?);
    let ctx = &mut *bonds as *mut Bonds as *mut c_void;
    match unsafe { gepdem_liggghts_attach(lig.handle, bond_fix.as_ptr(), post_force, ctx) } {
        0 => {}
        1 => bail!("the LIGGGHTS input defines no fix `{}` for the bonds", bond_fix.to_string_lossy()),
        _ => bail!("fix `{}` of the LIGGGHTS input is not `fix external`", bond_fix.to_string_lossy()),
    }
    let summary = drive(&lig, &mut bonds)?;
    deliver(&Message::Done(summary))?;
    drop(lig);
    Ok(())
}

fn drive(lig: &Liggghts, bonds: &mut Bonds) -> anyhow::Result<RunSummary> {
    let n = bonds.job.particles.len();
    lig.command("run 0 post no")?;
    if let Some(e) = bonds.error.take() {
        bail!("{e}");
    }
    let (dt, max_steps) = (bonds.job.timestep_s, bonds.job.max_steps);
    let sample_every = bonds.job.sample_every_steps.max(1);
    let frame_every = bonds.job.frame_every_steps.map(|e| e.max(1));
    let mut summary = RunSummary::default();
    if frame_every.is_some() {
        deliver(&Message::Frame(frame(bonds, &State::gather(lig, n), 0, 0.0)))?;
    }
    let (mut step, mut last_frame) = (0u64, 0u64);
    while step < max_steps {
        let next_sample = (step / sample_every + 1) * sample_every;
        let next_frame = frame_every.map_or(u64::MAX, |e| (step / e + 1) * e);
        let target = next_sample.min(next_frame).min(max_steps);
        lig.command(&format!("run {} pre no post no", target - step))?;
        if let Some(e) = bonds.error.take() {
            bail!("{e}");
        }
        step = target;
        let time = step as f64 * dt;
        let state = State::gather(lig, n);
        check_stability(bonds, &state, step)?;
        if next_frame == step {
            deliver(&Message::Frame(frame(bonds, &state, step, time)))?;
            last_frame = step;
        }
        if next_sample == step && !deliver(&Message::Sample(sample(bonds, &state, step, time)))? {
            break;
        }
    }
    summary.steps = step;
    summary.simulated_time_s = step as f64 * dt;
    summary.first_softening_step = bonds.first_softening_step;
    summary.first_break_step = bonds.first_break_step;
    if frame_every.is_some() && last_frame != step {
        deliver(&Message::Frame(frame(bonds, &State::gather(lig, n), step, summary.simulated_time_s)))?;
    }
    Ok(summary)
}

/// The blow-up limits every engine shares (native_dem::solver), at each report:
/// with shrink-wrapped boundaries LIGGGHTS would let an exploding specimen fly apart.
fn check_stability(bonds: &Bonds, state: &State, step: u64) -> anyhow::Result<()> {
    use native_dem::{MAX_ROTATION_PER_STEP_RAD, MAX_TRAVEL_RADII_PER_STEP};
    let dt = bonds.job.timestep_s;
    let rmin = bonds.job.particles.iter().map(|p| p.radius_m).fold(f64::INFINITY, f64::min);
    for (i, p) in bonds.job.particles.iter().enumerate() {
        if p.prescribed {
            continue;
        }
        let v = state.v(i);
        let travel = (v[0] * v[0] + v[1] * v[1]).sqrt() * dt;
        let turn = state.spin(i).abs() * dt;
        if !(travel.is_finite() && turn.is_finite() && state.x(i).iter().all(|c| c.is_finite())) {
            bail!("numerical instability at step {step}: particle {i} has a non-finite position or velocity");
        }
        if travel > MAX_TRAVEL_RADII_PER_STEP * rmin || turn > MAX_ROTATION_PER_STEP_RAD {
            bail!(
                "numerical instability at step {step}: particle {i} moves {travel:.3e} m and turns {turn:.3} rad per step \
                 (limits {:.3e} m, {MAX_ROTATION_PER_STEP_RAD} rad); the timestep {dt:e} s is probably above the \
                 critical timestep",
                MAX_TRAVEL_RADII_PER_STEP * rmin
            );
        }
    }
    Ok(())
}

fn sample(bonds: &Bonds, state: &State, step: u64, time_s: f64) -> Sample {
    let mut probe_force_n = Vec::new();
    let mut probe_position_m = Vec::new();
    for members in &bonds.job.probes {
        let (mut f, mut x) = ([0.0; 2], [0.0; 2]);
        for &i in members {
            let (fi, xi) = (bonds.force[i as usize], state.x(i as usize));
            for d in 0..2 {
                f[d] += fi[d];
                x[d] += xi[d];
            }
        }
        let count = members.len().max(1) as f64;
        probe_force_n.push(f);
        probe_position_m.push([x[0] / count, x[1] / count]);
    }
    // As native: free particles' motion, and the spin of turning pins.
    let mut kinetic = 0.0;
    for (i, p) in bonds.job.particles.iter().enumerate() {
        let w = state.spin(i);
        let v = state.v(i);
        kinetic += match (p.prescribed, p.turns_freely) {
            (false, _) => 0.5 * (p.mass_kg * (v[0] * v[0] + v[1] * v[1]) + p.inertia_kg_m2 * w * w),
            (true, true) => 0.5 * p.inertia_kg_m2 * w * w,
            (true, false) => 0.0,
        };
    }
    let mut counts = BondCounts::default();
    for h in &bonds.history {
        match h.state {
            BondState::Intact => counts.intact += 1,
            BondState::Softening => counts.softening += 1,
            BondState::BrokenTension => counts.broken_tension += 1,
            BondState::BrokenShear => counts.broken_shear += 1,
        }
    }
    Sample {
        step,
        time_s,
        probe_force_n,
        probe_position_m,
        kinetic_energy_j: kinetic,
        strain_energy_j: bonds.strain_energy(),
        bonds: counts,
    }
}

fn frame(bonds: &Bonds, state: &State, step: u64, time_s: f64) -> Frame {
    let particles = &bonds.job.particles;
    let n = particles.len();
    let mut bonded = vec![0u32; n];
    let mut broken = vec![0u32; n];
    for (b, h) in bonds.job.bonds.iter().zip(&bonds.history) {
        for a in [b.i as usize, b.j as usize] {
            bonded[a] += 1;
            broken[a] += h.state.is_broken() as u32;
        }
    }
    Frame {
        step,
        time_s,
        position_m: (0..n).map(|i| state.x(i)).collect(),
        radius_m: particles.iter().map(|p| p.radius_m).collect(),
        velocity_m_s: (0..n).map(|i| state.v(i)).collect(),
        force_n: bonds.force.clone(),
        damage: bonded.iter().zip(&broken).map(|(&k, &b)| if k == 0 { 0.0 } else { b as f64 / k as f64 }).collect(),
        group: particles.iter().map(|p| p.group_code).collect(),
        bond_pair: bonds.job.bonds.iter().map(|b| [b.i, b.j]).collect(),
        bond_state: bonds.history.iter().map(|h| h.state.frame_code()).collect(),
        bond_normal_stress_pa: (0..bonds.history.len()).map(|k| bonds.bond_response(k).edge_stress).collect(),
    }
}
