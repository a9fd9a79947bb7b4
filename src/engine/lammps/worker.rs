//! The LAMMPS worker process: builds the LAMMPS input from the scene and the
//! test's template, runs it in chunks, and reports back to the parent.

use std::collections::BTreeMap;
use std::ffi::{c_char, c_void, CString};
use std::io::{BufRead, Write};

use crate::engine::interface::Control;
use std::path::Path;

use anyhow::{bail, Context};

use super::job::{mpi_rank, Job};
use crate::engine::interface::{Protocol, SpeedUp};
use crate::engine::records::WorkerMessage as Message;
use crate::engine::records::{BondCounts, Frame, RunSummary, Sample};
use crate::scene::Scene;

#[allow(non_camel_case_types, non_snake_case, non_upper_case_globals, dead_code, clippy::all)]
mod sys {
    include!(concat!(env!("OUT_DIR"), "/lammps_bindings.rs"));
}

unsafe extern "C" {
    fn gepdem_register_styles(handle: *mut c_void);
    fn gepdem_world(handle: *mut c_void, rank: *mut i32, size: *mut i32);
    fn gepdem_broadcast_int(handle: *mut c_void, value: i32) -> i32;
    fn gepdem_gather_bond_columns(handle: *mut c_void, natoms: i32, per_atom: i32, state: *mut f64, stress: *mut f64);
}

/// Columns per bond slot in d2_gepdem_bond_history (as in gepdem_styles.cpp).
const HISTORY_COLUMNS: usize = 5;
/// Columns per bond slot in d2_gepdem_bond_rest: rest length and rest vector.
const REST_COLUMNS: usize = 3;
/// Partner tag, shear displacement, step last updated: as in gepdem_styles.cpp.
const CONTACT_COLUMNS: usize = 3;
/// Every virtual test loads its specimen by prescribed group motions, so one
/// template runs them all: a new test needs no input file of its own.
const BONDED_SPECIMEN: &str = include_str!("../../../lammps_inputs/bonded_specimen.in");

/// An open LAMMPS instance with gepdem's styles registered. LAMMPS errors exit the process.
pub struct Lammps {
    handle: *mut c_void,
    /// This process's MPI rank in LAMMPS's world (0 when serial).
    pub rank: i32,
}

impl Lammps {
    /// `quiet`: no screen output (the worker's stdout carries its messages to the parent).
    fn open(log: &Path, quiet: bool) -> Lammps {
        let log = log.to_string_lossy();
        let mut words = vec!["gepdem", "-log", &log];
        if quiet {
            words.extend(["-screen", "none"]);
        }
        let args: Vec<CString> = words.iter().map(|a| CString::new(*a).unwrap()).collect();
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr() as *mut c_char).collect();
        unsafe {
            let handle = sys::lammps_open_no_mpi(argv.len() as i32, argv.as_mut_ptr(), std::ptr::null_mut());
            gepdem_register_styles(handle);
            let (mut rank, mut ranks) = (0, 1);
            gepdem_world(handle, &mut rank, &mut ranks);
            Lammps { handle, rank }
        }
    }

    fn command(&self, cmd: &str) {
        let c = CString::new(cmd).unwrap();
        unsafe {
            sys::lammps_command(self.handle, c.as_ptr() as *mut c_char);
        }
    }

    fn file(&self, path: &Path) {
        let c = CString::new(path.to_string_lossy().as_bytes()).unwrap();
        unsafe { sys::lammps_file(self.handle, c.as_ptr() as *mut c_char) }
    }

    fn thermo(&self, keyword: &str) -> f64 {
        let c = CString::new(keyword).unwrap();
        unsafe { sys::lammps_get_thermo(self.handle, c.as_ptr() as *mut c_char) }
    }
}

impl Drop for Lammps {
    fn drop(&mut self) {
        // LAMMPS initialised MPI when it opened, so every rank must finalise it.
        unsafe {
            sys::lammps_close(self.handle);
            sys::lammps_mpi_finalize();
        }
    }
}

/// Contact-history slots per atom for gepdem/contact: twice the most discs of
/// the smallest radius that fit, touching, around the largest (2π over the
/// angle each subtends), and 16 more. Soft adhesive discs squeezed ahead of a
/// DCB's crack overlap far more neighbours than rigid ones could touch (22
/// slots were too few there); a lookup costs only the slots in use, so the
/// margin costs memory alone.
fn contact_slots(scene: &Scene) -> usize {
    let radii = scene.particles.iter().map(|q| q.radius_m);
    let (smallest, largest) = radii.fold((f64::INFINITY, 0.0_f64), |(lo, hi), r| (lo.min(r), hi.max(r)));
    if !(smallest > 0.0) {
        return 1;
    }
    let half_angle = (smallest / (smallest + largest)).asin();
    2 * (std::f64::consts::PI / half_angle).floor() as usize + 16
}

/// Where each scene bond lives in LAMMPS: owning atom (its atom1) and slot.
fn bond_slots(scene: &Scene) -> (Vec<(usize, usize)>, usize) {
    let mut count = vec![0usize; scene.particles.len()];
    let slots = scene
        .bonds
        .iter()
        .map(|b| {
            let m = count[b.i as usize];
            count[b.i as usize] += 1;
            (b.i as usize, m)
        })
        .collect();
    (slots, count.into_iter().max().unwrap_or(0).max(1))
}

/// Atom type of each particle: 1 when free, 2 + k when moved by protocol motion k.
fn atom_types(scene: &Scene, protocol: &Protocol) -> Vec<usize> {
    let mut types = vec![1; scene.particles.len()];
    for (k, motion) in protocol.motions.iter().enumerate() {
        for &i in scene.group(&motion.group) {
            types[i as usize] = 2 + k;
        }
    }
    types
}

fn data_file(scene: &Scene, protocol: &Protocol) -> String {
    let types = atom_types(scene, protocol);
    let (lo, hi) = scene.particles.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
        (
            [lo[0].min(p.position_m[0] - p.radius_m), lo[1].min(p.position_m[1] - p.radius_m)],
            [hi[0].max(p.position_m[0] + p.radius_m), hi[1].max(p.position_m[1] + p.radius_m)],
        )
    });
    let mut s = format!(
        "gepdem scene: {} particles, {} bonds\n\n{} atoms\n{} atom types\n{} bonds\n{} bond types\n\n\
         {:.17e} {:.17e} xlo xhi\n{:.17e} {:.17e} ylo yhi\n-5e-4 5e-4 zlo zhi\n\nAtoms # hybrid sphere bond\n\n",
        scene.particles.len(),
        scene.bonds.len(),
        scene.particles.len(),
        1 + protocol.motions.len(),
        scene.bonds.len(),
        scene.bond_materials.len().max(1),
        lo[0],
        hi[0],
        lo[1],
        hi[1]
    );
    // Density here only satisfies read_data; the worker sets every mass explicitly.
    for (i, p) in scene.particles.iter().enumerate() {
        s.push_str(&format!(
            "{} {} {:.17e} {:.17e} 0 {:.17e} 1.0 1\n",
            i + 1,
            types[i],
            p.position_m[0],
            p.position_m[1],
            2.0 * p.radius_m
        ));
    }
    s.push_str("\nBonds\n\n");
    for (k, b) in scene.bonds.iter().enumerate() {
        s.push_str(&format!("{} {} {} {}\n", k + 1, b.material + 1, b.i + 1, b.j + 1));
    }
    s
}

const INITIAL_STATE: &str = "scene.init";

fn initial_state(scene: &Scene, protocol: &Protocol) -> String {
    let types = atom_types(scene, protocol);
    let mut s = String::new();
    for (i, p) in scene.particles.iter().enumerate() {
        let mass = native_dem::dim::particle_mass(p.density_kg_m3, p.radius_m) * protocol.mass_scale;
        let scale = protocol.inertia_scale.get(i).copied().unwrap_or(1.0);
        let (v, spin) = if types[i] == 1 {
            (protocol.initial_velocity(i, p.position_m), protocol.initial_spin(i))
        } else {
            // `gepdem/carry` leaves a prescribed atom's spin as set, so it keeps its initial
            // spin, as on the native engine; a pin that turns freely starts from it.
            (protocol.motions[types[i] - 2].velocity_m_s, protocol.initial_spin(i))
        };
        s.push_str(&format!(
            "set atom {id} mass {mass:.17e} d_gepdem_inertia_scale {scale:.17e} vx {:.17e} vy {:.17e} omega 0 0 {spin:.17e}\n",
            v[0],
            v[1],
            id = i + 1
        ));
    }
    s
}

fn fill(template: &str, values: &BTreeMap<&str, String>) -> anyhow::Result<String> {
    let mut out = template.to_string();
    for (key, value) in values {
        out = out.replace(&format!("{{{{{key}}}}}"), value);
    }
    if let Some(k) = out.find("{{") {
        bail!("LAMMPS template placeholder left unfilled: {}", &out[k..(k + 40).min(out.len())]);
    }
    Ok(out)
}

fn input_script(job: &Job, data: &Path) -> anyhow::Result<String> {
    let (scene, protocol) = (&job.scene, &job.protocol);
    let template = BONDED_SPECIMEN;
    let contact = scene.contact.context("the scene has no contact material")?;
    let (_, per_atom) = bond_slots(scene);
    if let Some(message) = scene.bond_materials.iter().find_map(|p| p.extensions_error()) {
        bail!("{message}");
    }
    let longest = scene
        .bond_materials
        .iter()
        .map(|p| {
            let r = scene.particles.iter().map(|q| q.radius_m).fold(0.0, f64::max);
            let b = native_dem::laws::SoftBond::new(p, r, r, 2.0 * r);
            2.0 * r + b.break_stretch
        })
        .fold(0.0, f64::max);
    let coeffs: Vec<String> = scene
        .bond_materials
        .iter()
        .enumerate()
        .map(|(k, p)| {
            format!(
                "bond_coeff      {} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {} {} {:.17e}",
                k + 1,
                p.emod_pa,
                p.kratio,
                p.rmul,
                p.ref_strength_pa,
                p.beta,
                p.friction_angle_rad,
                p.softening_factor,
                p.cut,
                p.compression_ratio,
                p.tension_stiffening,
                p.break_rule as i32,
                p.law as i32,
                p.dilatation_sensitivity
            )
        })
        .collect();
    let groups: Vec<String> = protocol
        .motions
        .iter()
        .enumerate()
        .map(|(k, m)| format!("group           {} type {}", m.group, k + 2))
        .collect();
    let fixes: Vec<String> = protocol
        .motions
        .iter()
        .map(|m| {
            let s = protocol.speed_up.unwrap_or(SpeedUp { from_step: 0, to_step: 0, factor: 1.0 });
            let carried = format!(
                "{:.17e} {:.17e} {} {} {:.17e}",
                m.velocity_m_s[0], m.velocity_m_s[1], s.from_step, s.to_step, s.factor
            );
            if protocol.turning_freely.contains(&m.group) {
                format!("fix             pin_{0} {0} gepdem/pin {1:.17e} {carried}", m.group, protocol.local_damping)
            } else {
                format!("fix             carry_{0} {0} gepdem/carry {carried}", m.group)
            }
        })
        .collect();
    let values = BTreeMap::from([
        ("test", protocol.label.clone()),
        ("comm_cutoff_m", format!("{:.6e}", 1.5 * longest)),
        ("history_columns", (HISTORY_COLUMNS * per_atom).to_string()),
        ("rest_columns", (REST_COLUMNS * per_atom).to_string()),
        ("contact_history_columns", (CONTACT_COLUMNS * contact_slots(scene)).to_string()),
        ("data_file", data.file_name().unwrap().to_string_lossy().into_owned()),
        ("contact_cutoff_m", format!("{:.17e}", 2.0 * scene.particles.iter().map(|q| q.radius_m).fold(0.0, f64::max))),
        ("skin_m", format!("{:.17e}", protocol.skin_m)),
        // Binning refuses boxes much smaller than the cutoff; tiny scenes use the O(N²) search.
        ("neighbor_style", if scene.particles.len() < 500 { "nsq" } else { "bin" }.to_string()),
        ("contact_emod_pa", format!("{:.17e}", contact.stiffness_from.emod_pa)),
        ("contact_kratio", format!("{:.17e}", contact.stiffness_from.kratio)),
        ("contact_rmul", format!("{:.17e}", contact.stiffness_from.rmul)),
        ("contact_friction", format!("{:.17e}", contact.friction)),
        ("bond_coeffs", coeffs.join("\n")),
        ("motion_groups", groups.join("\n")),
        ("motion_fixes", fixes.join("\n")),
        ("timestep_s", format!("{:.17e}", protocol.timestep_s)),
        ("local_damping", format!("{:.17e}", protocol.local_damping)),
        ("sample_every_steps", protocol.sample_every_steps.max(1).to_string()),
        ("max_steps", protocol.max_steps.to_string()),
        ("initial_state_file", INITIAL_STATE.to_string()),
    ]);
    fill(template, &values)
}

/// Every atom's state on every rank, ordered by atom ID (= scene index + 1),
/// gathered collectively each time the parent needs a sample or a frame.
struct State {
    x: Vec<f64>,
    v: Vec<f64>,
    f: Vec<f64>,
    omega: Vec<f64>,
    rmass: Vec<f64>,
    radius: Vec<f64>,
    /// Per (atom, bond slot): state and edge stress, as in the bond history.
    bond_state: Vec<f64>,
    bond_stress: Vec<f64>,
    per_atom: usize,
}

impl State {
    fn gather(lmp: &Lammps, n: usize, per_atom: usize) -> State {
        let vector = |name: &str, count: usize| {
            let mut out = vec![0.0; n * count];
            let c = CString::new(name).unwrap();
            unsafe {
                sys::lammps_gather_atoms(
                    lmp.handle,
                    c.as_ptr() as *mut c_char,
                    1,
                    count as i32,
                    out.as_mut_ptr() as *mut c_void,
                )
            };
            out
        };
        let mut bond_state = vec![0.0; n * per_atom];
        let mut bond_stress = vec![0.0; n * per_atom];
        unsafe {
            gepdem_gather_bond_columns(
                lmp.handle,
                n as i32,
                per_atom as i32,
                bond_state.as_mut_ptr(),
                bond_stress.as_mut_ptr(),
            )
        };
        State {
            x: vector("x", 3),
            v: vector("v", 3),
            f: vector("f", 3),
            omega: vector("omega", 3),
            rmass: vector("rmass", 1),
            radius: vector("radius", 1),
            bond_state,
            bond_stress,
            per_atom,
        }
    }
    fn vec2(a: &[f64], i: usize) -> [f64; 2] {
        [a[3 * i], a[3 * i + 1]]
    }
    fn spin(&self, i: usize) -> f64 {
        self.omega[3 * i + 2]
    }
    fn bond_state(&self, (i, m): (usize, usize)) -> i32 {
        self.bond_state[i * self.per_atom + m] as i32
    }
    fn bond_stress(&self, (i, m): (usize, usize)) -> f64 {
        self.bond_stress[i * self.per_atom + m]
    }
}

/// Where the run's messages go. `deliver` returns the caller's decision for a sample.
pub trait Sink {
    fn deliver(&mut self, message: Message) -> anyhow::Result<Control>;
}

/// The worker process: rank 0 writes JSON lines to stdout and reads the
/// parent's "continue"/"stop" from stdin; other ranks stay silent.
struct Pipe {
    rank: i32,
}

impl Sink for Pipe {
    fn deliver(&mut self, message: Message) -> anyhow::Result<Control> {
        if self.rank != 0 {
            return Ok(Control::Continue);
        }
        let mut out = std::io::stdout().lock();
        serde_json::to_writer(&mut out, &message)?;
        out.write_all(b"\n")?;
        out.flush()?;
        if !matches!(message, Message::Sample(_)) {
            return Ok(Control::Continue);
        }
        let mut line = String::new();
        std::io::stdin().lock().read_line(&mut line)?;
        Ok(if line.trim() == "continue" { Control::Continue } else { Control::Stop })
    }
}

/// `gepdem lammps-worker JOB`: runs one job for the parent; returns only when
/// it has finished (LAMMPS errors exit the process). Under `mpirun` every rank runs this.
pub fn run_worker(job_path: &Path) -> anyhow::Result<()> {
    let job: Job =
        serde_json::from_slice(&std::fs::read(job_path).with_context(|| format!("reading {}", job_path.display()))?)
            .context("malformed LAMMPS job")?;
    let lmp = open_job(&job)?;
    let mut pipe = Pipe { rank: lmp.rank };
    drive(&job, &lmp, &mut pipe)?;
    Ok(())
}

/// Writes the job's files and opens LAMMPS on them (collectively under MPI).
pub fn open_job(job: &Job) -> anyhow::Result<Lammps> {
    let (scene, protocol) = (&job.scene, &job.protocol);
    std::fs::create_dir_all(&job.workdir)?;
    let data = job.workdir.join("scene.data");
    let input = job.workdir.join(format!("{}.in", protocol.label));
    // LAMMPS reads its input and data files on rank 0 only, so rank 0 alone writes them.
    if mpi_rank() == 0 {
        std::fs::write(&data, data_file(scene, protocol))?;
        std::fs::write(job.workdir.join(INITIAL_STATE), initial_state(scene, protocol))?;
        std::fs::write(&input, input_script(job, &data)?)?;
    }
    std::env::set_current_dir(&job.workdir)?;
    let lmp = Lammps::open(&job.workdir.join("log.lammps"), true);
    lmp.file(&input);
    let natoms = unsafe { sys::lammps_get_natoms(lmp.handle) } as usize;
    if natoms != scene.particles.len() {
        bail!("LAMMPS holds {natoms} atoms, the scene {}", scene.particles.len());
    }
    Ok(lmp)
}

/// Runs the protocol in chunks up to each sample or frame. Every rank calls
/// this; rank 0's decision after each sample is broadcast to all.
pub fn drive(job: &Job, lmp: &Lammps, sink: &mut dyn Sink) -> anyhow::Result<RunSummary> {
    let (scene, protocol) = (&job.scene, &job.protocol);
    let n = scene.particles.len();
    lmp.command("run 0 post no");
    let (slots, per_atom) = bond_slots(scene);
    let types = atom_types(scene, protocol);
    let dt = protocol.timestep_s;
    let sample_every = protocol.sample_every_steps.max(1);
    let mut summary = RunSummary::default();
    if protocol.frame_every_steps.is_some() {
        sink.deliver(Message::Frame(frame(scene, &State::gather(lmp, n, per_atom), &slots, 0, 0.0)))?;
    }
    let mut step = 0u64;
    let mut last_frame = 0u64;
    while step < protocol.max_steps {
        let next_sample = (step / sample_every + 1) * sample_every;
        let next_frame = protocol.frame_every_steps.map_or(u64::MAX, |e| (step / e.max(1) + 1) * e.max(1));
        let target = next_sample.min(next_frame).min(protocol.max_steps);
        lmp.command(&format!("run {} pre no post no", target - step));
        step = target;
        let time = step as f64 * dt;
        if next_frame == step {
            sink.deliver(Message::Frame(frame(scene, &State::gather(lmp, n, per_atom), &slots, step, time)))?;
            last_frame = step;
        }
        if next_sample == step {
            let energy = lmp.thermo("ebond") + lmp.thermo("epair");
            let state = State::gather(lmp, n, per_atom);
            for &slot in &slots {
                let s = state.bond_state(slot);
                if s >= 1 {
                    summary.first_softening_step.get_or_insert(step);
                }
                if s >= 2 {
                    summary.first_break_step.get_or_insert(step);
                }
            }
            check_stability(&state, protocol, step)?;
            let decision =
                sink.deliver(Message::Sample(sample(scene, protocol, &types, &state, &slots, step, time, energy)));
            let carry_on = matches!(decision, Ok(Control::Continue));
            if unsafe { gepdem_broadcast_int(lmp.handle, carry_on as i32) } == 0 {
                decision?;
                break;
            }
        }
    }
    summary.steps = step;
    summary.simulated_time_s = step as f64 * dt;
    if protocol.frame_every_steps.is_some() && last_frame != step {
        sink.deliver(Message::Frame(frame(
            scene,
            &State::gather(lmp, n, per_atom),
            &slots,
            step,
            summary.simulated_time_s,
        )))?;
    }
    sink.deliver(Message::Done(summary.clone()))?;
    Ok(summary)
}

/// The native solver's blow-up tests (native_dem::solver), applied at each
/// sample: LAMMPS with shrink-wrapped boundaries would let an exploding
/// specimen fly apart without complaint. Every rank holds the same gathered
/// state, so every rank stops together.
fn check_stability(state: &State, protocol: &Protocol, step: u64) -> anyhow::Result<()> {
    use native_dem::{MAX_ROTATION_PER_STEP_RAD as MAX_ROTATION_RAD, MAX_TRAVEL_RADII_PER_STEP as MAX_TRAVEL_RADII};
    let dt = protocol.timestep_s;
    let rmin = state.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    for i in 0..state.radius.len() {
        let v = State::vec2(&state.v, i);
        let travel = (v[0] * v[0] + v[1] * v[1]).sqrt() * dt;
        let turn = state.spin(i).abs() * dt;
        if !(travel.is_finite() && turn.is_finite() && State::vec2(&state.x, i).iter().all(|c| c.is_finite())) {
            bail!("numerical instability at step {step}: particle {i} has a non-finite position or velocity");
        }
        if travel > MAX_TRAVEL_RADII * rmin || turn > MAX_ROTATION_RAD {
            bail!(
                "numerical instability at step {step}: particle {i} moves {travel:.3e} m and turns {turn:.3} rad per step \
                 (limits {:.3e} m, {MAX_ROTATION_RAD} rad); the timestep {dt:e} s is probably above the critical timestep",
                MAX_TRAVEL_RADII * rmin
            );
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn sample(
    scene: &Scene,
    protocol: &Protocol,
    types: &[usize],
    state: &State,
    slots: &[(usize, usize)],
    step: u64,
    time_s: f64,
    strain_energy_j: f64,
) -> Sample {
    let mut probe_force_n = Vec::new();
    let mut probe_position_m = Vec::new();
    for name in &protocol.probes {
        let members = scene.group(name);
        let (mut f, mut x) = ([0.0; 2], [0.0; 2]);
        for &i in members {
            let (fi, xi) = (State::vec2(&state.f, i as usize), State::vec2(&state.x, i as usize));
            for d in 0..2 {
                f[d] += fi[d];
                x[d] += xi[d];
            }
        }
        let n = members.len().max(1) as f64;
        probe_force_n.push(f);
        probe_position_m.push([x[0] / n, x[1] / n]);
    }
    // As the native engine counts it: free particles, and the spin of freely turning pins.
    let mut kinetic = 0.0;
    for i in 0..scene.particles.len() {
        let (m, r, s) = (state.rmass[i], state.radius[i], protocol.inertia_scale.get(i).copied().unwrap_or(1.0));
        let w = state.spin(i);
        let spin_energy = 0.5 * native_dem::dim::particle_inertia(m, r) * s * w * w;
        if types[i] == 1 {
            let v = State::vec2(&state.v, i);
            kinetic += 0.5 * m * (v[0] * v[0] + v[1] * v[1]) + spin_energy;
        } else if protocol.turning_freely.contains(&protocol.motions[types[i] - 2].group) {
            kinetic += spin_energy;
        }
    }
    let mut bonds = BondCounts::default();
    for &slot in slots {
        match state.bond_state(slot) {
            0 => bonds.intact += 1,
            1 => bonds.softening += 1,
            2 => bonds.broken_tension += 1,
            _ => bonds.broken_shear += 1,
        }
    }
    Sample { step, time_s, probe_force_n, probe_position_m, kinetic_energy_j: kinetic, strain_energy_j, bonds }
}

fn frame(scene: &Scene, state: &State, slots: &[(usize, usize)], step: u64, time_s: f64) -> Frame {
    let n = scene.particles.len();
    let mut bonded = vec![0u32; n];
    let mut broken = vec![0u32; n];
    let mut bond_state = Vec::with_capacity(slots.len());
    let mut stress = Vec::with_capacity(slots.len());
    for (b, &slot) in scene.bonds.iter().zip(slots) {
        let s = state.bond_state(slot);
        for a in [b.i as usize, b.j as usize] {
            bonded[a] += 1;
            broken[a] += (s >= 2) as u32;
        }
        bond_state.push(s.min(2) as u8);
        stress.push(if s >= 2 { 0.0 } else { state.bond_stress(slot) });
    }
    Frame {
        step,
        time_s,
        position_m: (0..n).map(|i| State::vec2(&state.x, i)).collect(),
        radius_m: state.radius.clone(),
        velocity_m_s: (0..n).map(|i| State::vec2(&state.v, i)).collect(),
        force_n: (0..n).map(|i| State::vec2(&state.f, i)).collect(),
        damage: bonded.iter().zip(&broken).map(|(&k, &b)| if k == 0 { 0.0 } else { b as f64 / k as f64 }).collect(),
        group: scene.group_codes(),
        bond_pair: scene.bonds.iter().map(|b| [b.i, b.j]).collect(),
        bond_state,
        bond_normal_stress_pa: stress,
    }
}

/// `gepdem lammps-run SCRIPT`: reruns a saved input with gepdem's styles registered.
pub fn run_script(script: &Path) -> anyhow::Result<()> {
    let script = script.canonicalize().with_context(|| format!("cannot open {}", script.display()))?;
    let dir = script.parent().unwrap_or(Path::new("."));
    std::env::set_current_dir(dir)?;
    let lmp = Lammps::open(&dir.join("log.rerun.lammps"), false);
    lmp.file(&script);
    Ok(())
}
