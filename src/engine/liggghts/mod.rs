//! `--engine liggghts`: the scene and protocol run on Debian's LIGGGHTS 3.8.0.
//!
//! LIGGGHTS has no bonded granular model, so the soft bonds are computed by
//! native_dem's own law in a `fix external` callback; never-bonded pairs touch
//! through LIGGGHTS's granular pair style (hooke/stiffness with the native
//! contact's stiffness and friction). The worker is its own binary,
//! `gepdem-liggghts-worker`, linked against libliggghts only: libliggghts and
//! liblammps export the same symbols and must never share a process, and a
//! LIGGGHTS error exits its process. The parent writes the input files and a
//! resolved job, then relays samples and frames as the LAMMPS engine does.
//!
//! Serial only: bond history lives with the bond (atom tags) in the worker,
//! which sees every atom; `--mpi N` with N > 1 is refused.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{bail, Context};
use native_dem::dim::Vect;

use super::interface::{Engine, EngineError, EngineOptions, Observer, Protocol, SpeedUp};
use super::records::RunSummary;
use crate::scene::Scene;

pub mod wire;

use wire::Job;

/// Every virtual test loads its specimen by prescribed group motions, so one
/// template runs them all: a new test needs no input file of its own.
const BONDED_SPECIMEN: &str = include_str!("../../../lammps_inputs/liggghts/bonded_specimen.in");
const BOND_FIX: &str = "bonds";
const WORKER: &str = "gepdem-liggghts-worker";

pub struct LiggghtsEngine {
    workdir: Option<PathBuf>,
}

pub fn create(options: &EngineOptions) -> anyhow::Result<Box<dyn Engine>> {
    match options.mpi_ranks {
        Some(0) => bail!("--mpi 0: give at least one MPI rank"),
        Some(n) if n > 1 => bail!(
            "--mpi {n}: the LIGGGHTS engine is serial-only (its bond callback sees every atom on one rank); \
             run it without --mpi, or use --engine lammps for MPI"
        ),
        _ => {}
    }
    Ok(Box::new(LiggghtsEngine { workdir: options.workdir.clone() }))
}

fn failed(message: impl Into<String>) -> EngineError {
    EngineError::Failed { engine: "liggghts".into(), message: message.into() }
}

/// The worker binary: $GEPDEM_LIGGGHTS_WORKER, else beside this executable
/// (or beside $GEPDEM_BIN, or one directory up, where a test harness in
/// target/*/deps finds it).
fn worker_binary() -> Result<PathBuf, EngineError> {
    if let Some(path) = std::env::var_os("GEPDEM_LIGGGHTS_WORKER") {
        return Ok(PathBuf::from(path));
    }
    let exe = std::env::current_exe().map_err(|e| failed(format!("cannot find the gepdem binary: {e}")))?;
    let mut dirs: Vec<PathBuf> = Vec::new();
    for anchor in [Some(exe), std::env::var_os("GEPDEM_BIN").map(PathBuf::from)].into_iter().flatten() {
        if let Some(dir) = anchor.parent() {
            dirs.push(dir.to_path_buf());
            if let Some(up) = dir.parent() {
                dirs.push(up.to_path_buf());
            }
        }
    }
    dirs.iter().map(|d| d.join(WORKER)).find(|p| p.is_file()).ok_or_else(|| {
        failed(format!(
            "cannot find the `{WORKER}` binary beside gepdem (looked in {}); build it with \
             `cargo build --release --features liggghts`, or name it in GEPDEM_LIGGGHTS_WORKER",
            dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
        ))
    })
}

/// Atom types: one for the free particles and one per prescribed motion, each
/// only if it has members, numbered from 1 in that order (LIGGGHTS refuses a
/// granular system whose types do not start at 1).
struct Typing {
    /// Per particle: the protocol motion moving it, if any (the last one naming it wins).
    motion_of: Vec<Option<usize>>,
    /// Per particle, its atom type.
    types: Vec<usize>,
    free_type: Option<usize>,
    motion_type: Vec<Option<usize>>,
    ntypes: usize,
}

impl Typing {
    fn of(scene: &Scene, protocol: &Protocol) -> Typing {
        let mut motion_of = vec![None; scene.particles.len()];
        for (k, motion) in protocol.motions.iter().enumerate() {
            for &i in scene.group(&motion.group) {
                motion_of[i as usize] = Some(k);
            }
        }
        let mut used = vec![false; 1 + protocol.motions.len()];
        for m in &motion_of {
            used[m.map_or(0, |k| k + 1)] = true;
        }
        let mut next = 0;
        let numbers: Vec<Option<usize>> = used
            .iter()
            .map(|&u| {
                u.then(|| {
                    next += 1;
                    next
                })
            })
            .collect();
        let types = motion_of.iter().map(|m| numbers[m.map_or(0, |k| k + 1)].unwrap_or(1)).collect();
        Typing { motion_of, types, free_type: numbers[0], motion_type: numbers[1..].to_vec(), ntypes: next.max(1) }
    }

    fn group_line(name: &str, t: Option<usize>) -> String {
        match t {
            Some(t) => format!("group           {name} type {t}"),
            // LIGGGHTS 3.8 has no `group ID empty`.
            None => format!("group           {name} subtract all all"),
        }
    }
}

fn data_file(scene: &Scene, typing: &Typing) -> String {
    let (types, ntypes) = (&typing.types, typing.ntypes);
    let (lo, hi) = scene.particles.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
        (
            [lo[0].min(p.position_m[0] - p.radius_m), lo[1].min(p.position_m[1] - p.radius_m)],
            [hi[0].max(p.position_m[0] + p.radius_m), hi[1].max(p.position_m[1] + p.radius_m)],
        )
    });
    let mut s = format!(
        "gepdem scene: {} particles (bonds live in gepdem-liggghts-worker)\n\n{} atoms\n{ntypes} atom types\n\n\
         {:.17e} {:.17e} xlo xhi\n{:.17e} {:.17e} ylo yhi\n-5e-4 5e-4 zlo zhi\n\nAtoms\n\n",
        scene.particles.len(),
        scene.particles.len(),
        lo[0],
        hi[0],
        lo[1],
        hi[1]
    );
    // atom_style granular: id type diameter density x y z. The density only
    // satisfies read_data; the worker sets every mass exactly.
    for (i, p) in scene.particles.iter().enumerate() {
        s.push_str(&format!(
            "{} {} {:.17e} 1000.0 {:.17e} {:.17e} 0\n",
            i + 1,
            types[i],
            2.0 * p.radius_m,
            p.position_m[0],
            p.position_m[1]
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
        bail!("LIGGGHTS template placeholder left unfilled: {}", &out[k..(k + 40).min(out.len())]);
    }
    Ok(out)
}

/// The native contact's stiffnesses for LIGGGHTS's per-type-pair constants.
/// Natively k_n·A = E·2m·min(r_i,r_j)/(r_i+r_j) per pair: a constant can only
/// hold one value, so it is the mean over the scene's bonded pairs (the pairs
/// that are neighbours in the packing, hence the likely contacts), exact for
/// equal radii. docs/liggghts.md gives the spread for polydisperse scenes.
fn contact_stiffness(scene: &Scene) -> anyhow::Result<(f64, f64, f64)> {
    let contact = scene.contact.context("the scene has no contact material")?;
    let model = native_dem::ContactModel { bond: contact.stiffness_from, friction: contact.friction };
    let radius = |i: u32| scene.particles.get(i as usize).map(|p| p.radius_m);
    let pairs: Vec<(f64, f64)> = scene.bonds.iter().filter_map(|b| Some((radius(b.i)?, radius(b.j)?))).collect();
    let (kn, kt) = if pairs.is_empty() {
        let r = scene.mean_radius_m();
        let law = model.between(r, r);
        (law.normal_stiffness, law.shear_stiffness)
    } else {
        let sum = pairs.iter().fold((0.0, 0.0), |(kn, kt), &(ri, rj)| {
            let law = model.between(ri, rj);
            (kn + law.normal_stiffness, kt + law.shear_stiffness)
        });
        (sum.0 / pairs.len() as f64, sum.1 / pairs.len() as f64)
    };
    Ok((kn, kt, contact.friction))
}

/// `fix move variable` lines that follow `SpeedUp` (LIGGGHTS has no fix of
/// gepdem's): each group's velocity as an equal-style variable of the step,
/// r = min(step, to) and q = max(r − from, 0) written with the comparison
/// operators LIGGGHTS knows. With no displacement variable, fix move advances
/// x by v·Δt. The bond callback then sets both from `SpeedUp::factor_at`, so
/// the bonds see the native engine's numbers to the last bit (LIGGGHTS's own
/// evaluation of these variables can differ in it).
fn speed_up_motion_fixes(protocol: &Protocol, s: SpeedUp) -> Vec<String> {
    let (from, to) = (s.from_step, s.to_step);
    let ramp = to.saturating_sub(from).max(1);
    let mut lines = vec![
        format!("variable        gepdem_r equal \"step*(step<={to})+{to}*(step>{to})\""),
        format!("variable        gepdem_q equal \"(v_gepdem_r-{from})*(v_gepdem_r>{from})\""),
        format!("variable        gepdem_speed equal \"1+{:.17e}*v_gepdem_q/{ramp}\"", s.factor - 1.0),
    ];
    for m in &protocol.motions {
        let [vx, vy] = m.velocity_m_s;
        lines.push(format!("variable        vx_{0} equal \"{1:.17e}*v_gepdem_speed\"", m.group, vx));
        lines.push(format!("variable        vy_{0} equal \"{1:.17e}*v_gepdem_speed\"", m.group, vy));
        lines
            .push(format!("fix             move_{0} {0} move variable NULL NULL NULL v_vx_{0} v_vy_{0} NULL", m.group));
    }
    lines
}

fn input_script(scene: &Scene, protocol: &Protocol, typing: &Typing) -> anyhow::Result<String> {
    let ntypes = typing.ntypes;
    let template = BONDED_SPECIMEN;
    let (kn, kt, friction) = contact_stiffness(scene)?;
    let matrix = |v: f64| vec![format!("{v:.17e}"); ntypes * ntypes].join(" ");
    let groups: Vec<String> = std::iter::once(Typing::group_line("free", typing.free_type))
        .chain(protocol.motions.iter().zip(&typing.motion_type).map(|(m, &t)| Typing::group_line(&m.group, t)))
        .collect();
    let fixes: Vec<String> = match protocol.speed_up {
        None => protocol
            .motions
            .iter()
            .map(|m| {
                format!(
                    "fix             move_{0} {0} move linear {1:.17e} {2:.17e} 0.0",
                    m.group, m.velocity_m_s[0], m.velocity_m_s[1]
                )
            })
            .collect(),
        Some(speed_up) => speed_up_motion_fixes(protocol, speed_up),
    };
    let values = BTreeMap::from([
        ("test", protocol.label.clone()),
        ("data_file", "scene.data".to_string()),
        ("ntypes", ntypes.to_string()),
        ("kn", matrix(kn)),
        ("kt", matrix(kt)),
        ("zero", matrix(0.0)),
        ("friction", matrix(friction)),
        ("skin_m", format!("{:.17e}", protocol.skin_m)),
        // Binning refuses boxes much smaller than the cutoff; tiny scenes use the O(N²) search.
        ("neighbor_style", if scene.particles.len() < 500 { "nsq" } else { "bin" }.to_string()),
        ("motion_groups", groups.join("\n")),
        ("motion_fixes", fixes.join("\n")),
        ("timestep_s", format!("{:.17e}", protocol.timestep_s)),
        ("local_damping", format!("{}", protocol.local_damping)),
        ("bond_fix", BOND_FIX.to_string()),
        ("sample_every_steps", protocol.sample_every_steps.max(1).to_string()),
        ("max_steps", protocol.max_steps.to_string()),
    ]);
    fill(template, &values)
}

/// The worker's job: the scene and protocol resolved to per-particle and per-bond numbers,
/// sized exactly as the native engine sizes them (native.rs).
fn job(scene: &Scene, protocol: &Protocol, typing: &Typing, workdir: &Path, input: &str) -> anyhow::Result<Job> {
    let n = scene.particles.len();
    if !protocol.inertia_scale.is_empty() && protocol.inertia_scale.len() != n {
        bail!("the protocol scales {} rotational inertias for {n} particles", protocol.inertia_scale.len());
    }
    let codes = scene.group_codes();
    let mut turning = vec![false; n];
    for group in &protocol.turning_freely {
        for &i in scene.group(group) {
            turning[i as usize] = true;
        }
    }
    let particles: Vec<wire::Particle> = scene
        .particles
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mass = native_dem::dim::particle_mass(p.density_kg_m3, p.radius_m) * protocol.mass_scale;
            let scale = protocol.inertia_scale.get(i).copied().unwrap_or(1.0);
            let motion = typing.motion_of[i];
            let prescribed = motion.is_some();
            let velocity = match motion {
                Some(k) => protocol.motions[k].velocity_m_s,
                None => protocol.initial_velocity(i, p.position_m),
            };
            wire::Particle {
                position_m: p.position_m,
                radius_m: p.radius_m,
                mass_kg: mass,
                inertia_kg_m2: native_dem::dim::particle_inertia(mass, p.radius_m) * scale,
                velocity_m_s: velocity,
                spin_rad_s: protocol.initial_spin(i),
                prescribed,
                turns_freely: prescribed && turning[i],
                group_code: codes[i],
            }
        })
        .collect();
    let mut bonds = Vec::with_capacity(scene.bonds.len());
    for b in &scene.bonds {
        let params = scene
            .bond_materials
            .get(b.material as usize)
            .with_context(|| format!("bond {}-{} refers to missing bond material {}", b.i, b.j, b.material))?;
        let (pi, pj) = (
            particles.get(b.i as usize).context("a bond names a missing particle")?,
            particles.get(b.j as usize).context("a bond names a missing particle")?,
        );
        let distance = (Vect::from(pj.position_m) - Vect::from(pi.position_m)).norm();
        let law = native_dem::laws::SoftBond::new(params, pi.radius_m, pj.radius_m, distance);
        let reduced_mass = pi.mass_kg * pj.mass_kg / (pi.mass_kg + pj.mass_kg);
        bonds.push(wire::Bond {
            i: b.i,
            j: b.j,
            material: b.material,
            dashpot: 2.0 * protocol.bond_damping_ratio * (reduced_mass * law.linear_normal_stiffness()).sqrt(),
        });
    }
    let contact = scene.contact.context("the scene has no contact material")?;
    Ok(Job {
        workdir: workdir.to_path_buf(),
        input: input.to_string(),
        bond_fix: BOND_FIX.into(),
        particles,
        bonds,
        bond_materials: scene.bond_materials.clone(),
        contact_stiffness_from: contact.stiffness_from,
        contact_friction: contact.friction,
        timestep_s: protocol.timestep_s,
        local_damping: protocol.local_damping,
        probes: protocol.probes.iter().map(|g| scene.group(g).to_vec()).collect(),
        sample_every_steps: protocol.sample_every_steps,
        frame_every_steps: protocol.frame_every_steps,
        max_steps: protocol.max_steps,
        speed_up: protocol.speed_up,
    })
}

/// Writes the data file, input and job into `workdir`; returns the job's path.
fn write_files(scene: &Scene, protocol: &Protocol, workdir: &Path) -> anyhow::Result<PathBuf> {
    // A group naming a particle the scene does not have would index out of bounds below.
    for (g, members) in &scene.groups {
        if let Some(&i) = members.iter().find(|&&i| i as usize >= scene.particles.len()) {
            bail!("group `{g}` names particle {i}, but the scene has {} particles", scene.particles.len());
        }
    }
    let typing = Typing::of(scene, protocol);
    let input = format!("{}.in", protocol.label);
    std::fs::write(workdir.join("scene.data"), data_file(scene, &typing))?;
    std::fs::write(workdir.join(&input), input_script(scene, protocol, &typing)?)?;
    let job = job(scene, protocol, &typing, workdir, &input)?;
    let path = workdir.join("job.json");
    std::fs::write(&path, serde_json::to_vec(&job)?)?;
    Ok(path)
}

impl Engine for LiggghtsEngine {
    fn name(&self) -> &'static str {
        "liggghts"
    }

    fn run(
        &mut self,
        scene: &Scene,
        protocol: &Protocol,
        observer: &mut dyn Observer,
    ) -> Result<RunSummary, EngineError> {
        if let Some(size) = super::worker_process::launched_by_mpirun() {
            return Err(failed(format!(
                "the LIGGGHTS engine is serial-only, but this process is one of {size} MPI ranks; run it without mpirun"
            )));
        }
        let workdir = self.workdir.clone().unwrap_or_else(scratch_dir);
        std::fs::create_dir_all(&workdir).map_err(|e| failed(format!("cannot create {}: {e}", workdir.display())))?;
        let workdir = workdir.canonicalize().map_err(|e| failed(format!("{}: {e}", workdir.display())))?;
        let job_path = write_files(scene, protocol, &workdir).map_err(|e| failed(format!("{e:#}")))?;
        let worker = worker_binary()?;
        let session = super::worker_process::MpiSessionDir::new()
            .map_err(|e| failed(format!("cannot create an Open MPI session folder: {e}")))?;
        let mut command = Command::new(&worker);
        session.apply(&mut command);
        let child = command
            .arg(&job_path)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| failed(format!("cannot start the LIGGGHTS worker {}: {e}", worker.display())))?;
        super::worker_process::relay("liggghts", child, observer, &workdir.join("log.liggghts"))
    }
}

fn scratch_dir() -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    std::env::temp_dir().join(format!("gepdem-liggghts-{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::SeqCst)))
}
