//! The LAMMPS worker process: builds the LAMMPS input from the scene and the
//! test's template, runs it in chunks, and reports back to the parent.

use std::collections::BTreeMap;
use std::ffi::{c_char, c_void, CString};
use std::io::{BufRead, Write};
use std::path::Path;

use anyhow::{bail, Context};

use super::{Job, Message};
use crate::engine::{BondCounts, Frame, Protocol, RunSummary, Sample};
use crate::scene::Scene;

#[allow(non_camel_case_types, non_snake_case, non_upper_case_globals, dead_code, clippy::all)]
mod sys {
    include!(concat!(env!("OUT_DIR"), "/lammps_bindings.rs"));
}

unsafe extern "C" {
    fn gepdem_register_styles(handle: *mut c_void);
    fn gepdem_custom_vector(handle: *mut c_void, name: *const c_char) -> *mut f64;
    fn gepdem_custom_array(handle: *mut c_void, name: *const c_char, cols: *mut i32) -> *mut *mut f64;
    fn gepdem_local_atoms(handle: *mut c_void) -> i32;
}

const HISTORY_COLUMNS: usize = 5;
const TEMPLATES: &[(&str, &str)] = &[("ut", include_str!("../../../lammps_inputs/ut.in"))];

/// An open LAMMPS instance with gepdem's styles registered. LAMMPS errors exit the process.
struct Lammps {
    handle: *mut c_void,
}

impl Lammps {
    fn open(log: &Path) -> Lammps {
        let args: Vec<CString> = ["gepdem", "-screen", "none", "-log", &log.to_string_lossy()]
            .iter()
            .map(|a| CString::new(*a).unwrap())
            .collect();
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr() as *mut c_char).collect();
        let mut handle: *mut c_void = std::ptr::null_mut();
        unsafe {
            sys::lammps_open_no_mpi(argv.len() as i32, argv.as_mut_ptr(), &mut handle);
            gepdem_register_styles(handle);
        }
        Lammps { handle }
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

    fn atom_array<T>(&self, name: &str) -> *mut T {
        let c = CString::new(name).unwrap();
        unsafe { sys::lammps_extract_atom(self.handle, c.as_ptr() as *mut c_char) as *mut T }
    }

    fn thermo(&self, keyword: &str) -> f64 {
        let c = CString::new(keyword).unwrap();
        unsafe { sys::lammps_get_thermo(self.handle, c.as_ptr() as *mut c_char) }
    }

    fn nlocal(&self) -> usize {
        unsafe { gepdem_local_atoms(self.handle) as usize }
    }
}

impl Drop for Lammps {
    fn drop(&mut self) {
        unsafe { sys::lammps_close(self.handle) }
    }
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
        let v = if types[i] == 1 {
            protocol.initial_stretch.as_ref().map_or([0.0, 0.0], |f| f.velocity_at(p.position_m))
        } else {
            protocol.motions[types[i] - 2].velocity_m_s
        };
        s.push_str(&format!(
            "set atom {id} mass {mass:.17e} d_gepdem_inertia_scale {scale:.17e} vx {:.17e} vy {:.17e}\n",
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
    let template = TEMPLATES
        .iter()
        .find(|(name, _)| *name == protocol.test)
        .map(|(_, t)| *t)
        .with_context(|| format!("no LAMMPS input template for test `{}` in lammps_inputs/", protocol.test))?;
    let contact = scene.contact.context("the scene has no contact material")?;
    let (_, per_atom) = bond_slots(scene);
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
                "bond_coeff      {} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {}",
                k + 1,
                p.emod_pa,
                p.kratio,
                p.rmul,
                p.ref_strength_pa,
                p.beta,
                p.friction_angle_rad,
                p.softening_factor,
                p.cut,
                p.break_rule as i32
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
            format!(
                "fix             move_{0} {0} move linear {1:.17e} {2:.17e} 0.0",
                m.group, m.velocity_m_s[0], m.velocity_m_s[1]
            )
        })
        .collect();
    let values = BTreeMap::from([
        ("test", protocol.test.clone()),
        ("comm_cutoff_m", format!("{:.6e}", 1.5 * longest)),
        ("history_columns", (HISTORY_COLUMNS * per_atom).to_string()),
        ("bonds_per_atom", per_atom.to_string()),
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

/// Raw views of the per-atom arrays of a serial run (local index = creation order).
struct Views {
    x: *mut *mut f64,
    v: *mut *mut f64,
    f: *mut *mut f64,
    omega: *mut *mut f64,
    rmass: *mut f64,
    radius: *mut f64,
    history: *mut *mut f64,
    scale: *mut f64,
}

impl Views {
    fn of(lmp: &Lammps) -> anyhow::Result<Views> {
        let name = |s: &str| CString::new(s).unwrap();
        let mut cols = 0;
        let views = unsafe {
            Views {
                x: lmp.atom_array("x"),
                v: lmp.atom_array("v"),
                f: lmp.atom_array("f"),
                omega: lmp.atom_array("omega"),
                rmass: lmp.atom_array("rmass"),
                radius: lmp.atom_array("radius"),
                history: gepdem_custom_array(lmp.handle, name("gepdem_bond_history").as_ptr(), &mut cols),
                scale: gepdem_custom_vector(lmp.handle, name("gepdem_inertia_scale").as_ptr()),
            }
        };
        if views.history.is_null() || views.scale.is_null() {
            bail!("the LAMMPS input did not define the gepdem per-atom arrays");
        }
        Ok(views)
    }
    fn vec2(&self, a: *mut *mut f64, i: usize) -> [f64; 2] {
        unsafe {
            let row = *a.add(i);
            [*row, *row.add(1)]
        }
    }
    fn spin(&self, i: usize) -> f64 {
        unsafe { *(*self.omega.add(i)).add(2) }
    }
    fn bond(&self, (i, m): (usize, usize), column: usize) -> f64 {
        unsafe { *(*self.history.add(i)).add(HISTORY_COLUMNS * m + column) }
    }
}

/// Runs one job; returns only when it has finished (LAMMPS errors exit the process).
pub fn run_worker(job_path: &Path) -> anyhow::Result<()> {
    let job: Job =
        serde_json::from_slice(&std::fs::read(job_path).with_context(|| format!("reading {}", job_path.display()))?)
            .context("malformed LAMMPS job")?;
    let (scene, protocol) = (&job.scene, &job.protocol);
    let data = job.workdir.join("scene.data");
    std::fs::write(&data, data_file(scene, protocol))?;
    std::fs::write(job.workdir.join(INITIAL_STATE), initial_state(scene, protocol))?;
    let script = input_script(&job, &data)?;
    let input = job.workdir.join(format!("{}.in", protocol.test));
    std::fs::write(&input, &script)?;
    std::env::set_current_dir(&job.workdir)?;
    let lmp = Lammps::open(&job.workdir.join("log.lammps"));
    lmp.file(&input);
    let n = scene.particles.len();
    if lmp.nlocal() != n {
        bail!("LAMMPS holds {} atoms, the scene {n}: the LAMMPS engine is serial for now", lmp.nlocal());
    }
    let views = Views::of(&lmp)?;
    lmp.command("run 0 post no");
    let (slots, _) = bond_slots(scene);
    let mut out = std::io::stdout().lock();
    let stdin = std::io::stdin();
    let mut replies = stdin.lock().lines();
    let mut send = |m: &Message| -> anyhow::Result<()> {
        serde_json::to_writer(&mut out, m)?;
        out.write_all(b"\n")?;
        out.flush()?;
        Ok(())
    };
    let dt = protocol.timestep_s;
    let sample_every = protocol.sample_every_steps.max(1);
    let mut summary = RunSummary::default();
    if protocol.frame_every_steps.is_some() {
        send(&Message::Frame(frame(scene, &views, &slots, 0, 0.0)))?;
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
            send(&Message::Frame(frame(scene, &views, &slots, step, time)))?;
            last_frame = step;
        }
        if next_sample == step {
            let s = sample(scene, protocol, &views, &slots, step, time, lmp.thermo("ebond") + lmp.thermo("epair"));
            for (k, &slot) in slots.iter().enumerate() {
                let state = views.bond(slot, 3) as i32;
                let _ = k;
                if state >= 1 {
                    summary.first_softening_step.get_or_insert(step);
                }
                if state >= 2 {
                    summary.first_break_step.get_or_insert(step);
                }
            }
            send(&Message::Sample(s))?;
            match replies.next() {
                Some(Ok(line)) if line.trim() == "continue" => {}
                _ => break,
            }
        }
    }
    summary.steps = step;
    summary.simulated_time_s = step as f64 * dt;
    if protocol.frame_every_steps.is_some() && last_frame != step {
        send(&Message::Frame(frame(scene, &views, &slots, step, summary.simulated_time_s)))?;
    }
    send(&Message::Done(summary))?;
    Ok(())
}

fn sample(
    scene: &Scene,
    protocol: &Protocol,
    views: &Views,
    slots: &[(usize, usize)],
    step: u64,
    time_s: f64,
    strain_energy_j: f64,
) -> Sample {
    let types = atom_types(scene, protocol);
    let mut probe_force_n = Vec::new();
    let mut probe_position_m = Vec::new();
    for name in &protocol.probes {
        let members = scene.group(name);
        let (mut f, mut x) = ([0.0; 2], [0.0; 2]);
        for &i in members {
            let (fi, xi) = (views.vec2(views.f, i as usize), views.vec2(views.x, i as usize));
            for d in 0..2 {
                f[d] += fi[d];
                x[d] += xi[d];
            }
        }
        let n = members.len().max(1) as f64;
        probe_force_n.push(f);
        probe_position_m.push([x[0] / n, x[1] / n]);
    }
    let mut kinetic = 0.0;
    for i in 0..scene.particles.len() {
        if types[i] != 1 {
            continue;
        }
        let (m, r, s) = unsafe { (*views.rmass.add(i), *views.radius.add(i), *views.scale.add(i)) };
        let v = views.vec2(views.v, i);
        let w = views.spin(i);
        kinetic += 0.5 * (m * (v[0] * v[0] + v[1] * v[1]) + native_dem::dim::particle_inertia(m, r) * s * w * w);
    }
    let mut bonds = BondCounts::default();
    for &slot in slots {
        match views.bond(slot, 3) as i32 {
            0 => bonds.intact += 1,
            1 => bonds.softening += 1,
            2 => bonds.broken_tension += 1,
            _ => bonds.broken_shear += 1,
        }
    }
    Sample { step, time_s, probe_force_n, probe_position_m, kinetic_energy_j: kinetic, strain_energy_j, bonds }
}

fn frame(scene: &Scene, views: &Views, slots: &[(usize, usize)], step: u64, time_s: f64) -> Frame {
    let n = scene.particles.len();
    let mut bonded = vec![0u32; n];
    let mut broken = vec![0u32; n];
    let mut bond_state = Vec::with_capacity(slots.len());
    let mut stress = Vec::with_capacity(slots.len());
    for (b, &slot) in scene.bonds.iter().zip(slots) {
        let state = views.bond(slot, 3) as i32;
        for a in [b.i as usize, b.j as usize] {
            bonded[a] += 1;
            broken[a] += (state >= 2) as u32;
        }
        bond_state.push(state.min(2) as u8);
        stress.push(if state >= 2 { 0.0 } else { views.bond(slot, 4) });
    }
    Frame {
        step,
        time_s,
        position_m: (0..n).map(|i| views.vec2(views.x, i)).collect(),
        radius_m: (0..n).map(|i| unsafe { *views.radius.add(i) }).collect(),
        velocity_m_s: (0..n).map(|i| views.vec2(views.v, i)).collect(),
        force_n: (0..n).map(|i| views.vec2(views.f, i)).collect(),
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
    let lmp = Lammps::open(&dir.join("log.rerun.lammps"));
    lmp.file(&script);
    Ok(())
}
