//! Native against LIGGGHTS on small bonded systems, before and through bond
//! failure (issue 8). Built only with `--features liggghts`.
#![cfg(feature = "liggghts")]

use std::collections::BTreeMap;

use gepdem::engine::{
    self, Control, EngineOptions, Frame, GroupMotion, InitialStretch, Observer, Protocol, RunSummary, Sample,
};
use gepdem::scene::{ContactMaterial, Scene, SceneBond, SceneParticle};
use native_dem::laws::SoftBondParams;

/// The paper's Table 4 soft bond, as the embedded defaults carry it.
fn table4() -> SoftBondParams {
    gepdem::config::defaults().material.soft_bond()
}

fn scene(points: &[([f64; 2], f64)], bonds: &[[u32; 2]], groups: &[(&str, Vec<u32>)]) -> Scene {
    let p = table4();
    Scene {
        particles: points
            .iter()
            .map(|&(position_m, radius_m)| SceneParticle { position_m, radius_m, density_kg_m3: 1400.0 })
            .collect(),
        bonds: bonds.iter().map(|&[i, j]| SceneBond { i, j, material: 0 }).collect(),
        bond_materials: vec![p],
        contact: Some(ContactMaterial { stiffness_from: p, friction: 0.5 }),
        groups: groups.iter().map(|(n, m)| (n.to_string(), m.clone())).collect::<BTreeMap<_, _>>(),
    }
}

/// Records every frame and sample.
#[derive(Default)]
struct Recorder {
    frames: Vec<Frame>,
    samples: Vec<Sample>,
}

impl Observer for Recorder {
    fn sample(&mut self, s: &Sample) -> Control {
        self.samples.push(s.clone());
        Control::Continue
    }
    fn frame(&mut self, f: &Frame) -> anyhow::Result<()> {
        self.frames.push(f.clone());
        Ok(())
    }
}

/// The LIGGGHTS worker is its own binary, not this test harness.
fn use_worker() {
    std::env::set_var("GEPDEM_LIGGGHTS_WORKER", env!("CARGO_BIN_EXE_gepdem-liggghts-worker"));
}

fn run(name: &str, scene: &Scene, protocol: &Protocol) -> (Recorder, RunSummary) {
    use_worker();
    let dir = tempfile::tempdir().unwrap();
    let mut e = engine::create(
        name,
        &EngineOptions { threads: Some(1), workdir: Some(dir.path().join("engine")), mpi_ranks: None },
    )
    .unwrap();
    let mut rec = Recorder::default();
    let summary = e.run(scene, protocol, &mut rec).unwrap_or_else(|err| panic!("{name}: {err}"));
    (rec, summary)
}

fn protocol(
    scene: &Scene,
    timestep_s: f64,
    steps: u64,
    motions: Vec<GroupMotion>,
    stretch: Option<InitialStretch>,
) -> Protocol {
    Protocol {
        test: "ut".into(),
        timestep_s,
        mass_scale: 1.0,
        inertia_scale: vec![1.0; scene.particles.len()],
        local_damping: 0.7,
        bond_damping_ratio: 0.0,
        skin_m: 3e-5,
        motions,
        initial_stretch: stretch,
        initial_velocity_m_s: Vec::new(),
        initial_spin_rad_s: Vec::new(),
        turning_freely: Vec::new(),
        probes: vec![],
        sample_every_steps: 1,
        frame_every_steps: Some(1000),
        max_steps: steps,
    }
}

fn worst_position_difference(a: &Recorder, b: &Recorder, scale: f64) -> f64 {
    assert_eq!(a.frames.len(), b.frames.len(), "frame counts differ");
    let mut worst: f64 = 0.0;
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        assert_eq!(fa.step, fb.step);
        for (pa, pb) in fa.position_m.iter().zip(&fb.position_m) {
            worst = worst.max(((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2)).sqrt() / scale);
        }
    }
    worst
}

/// Ten discs on a distorted triangular patch, every neighbour bonded, set moving
/// by a stretching and shearing velocity field: normal, shear and bending all work.
fn ten_disc_cluster() -> Scene {
    let r = 1.0e-4;
    let mut points = Vec::new();
    for row in 0..3 {
        let n = if row == 1 { 3 } else { 4 };
        for c in 0..n {
            let x = 2.0 * r * c as f64 + if row == 1 { r } else { 0.0 };
            let wiggle = 1.0 + 0.07 * (((row * 5 + c) % 3) as f64 - 1.0);
            points.push(([x, row as f64 * r * 3f64.sqrt()], r * wiggle));
        }
    }
    let mut bonds = Vec::new();
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            let (a, b): (&([f64; 2], f64), &([f64; 2], f64)) = (&points[i], &points[j]);
            let d = ((a.0[0] - b.0[0]).powi(2) + (a.0[1] - b.0[1]).powi(2)).sqrt();
            if d < 1.1 * (a.1 + b.1) {
                bonds.push([i as u32, j as u32]);
            }
        }
    }
    scene(&points, &bonds, &[])
}

fn positions_agree(name: &str, s: &Scene, p: &Protocol) -> f64 {
    let (native, ns) = run("native", s, p);
    let (liggghts, ls) = run("liggghts", s, p);
    assert!(ns.first_break_step.is_none() && ls.first_break_step.is_none(), "{name}: a bond broke");
    let worst = worst_position_difference(&native, &liggghts, 1.0e-4);
    println!("{name}: worst position difference over {} steps = {worst:.2e} × r", p.max_steps);
    assert!(worst < 1e-9, "{name}: positions differ by {worst:e} of a radius");
    worst
}

#[test]
fn two_and_ten_disc_systems_follow_the_same_trajectories_before_any_bond_breaks() {
    let pair = scene(&[([0.0, 0.0], 1.0e-4), ([1.6e-4, 1.5e-4], 1.3e-4)], &[[0, 1]], &[]);
    let cluster = ten_disc_cluster();
    let field = InitialStretch { origin_m: [0.0, 0.0], rate_1_s: [40.0, -25.0] };
    for (name, s) in [("pair", &pair), ("cluster", &cluster)] {
        let p = protocol(s, 2.0e-7, 10_000, vec![], Some(field.clone()));
        positions_agree(name, s, &p);
    }
    // The bond dashpot (which the LAMMPS engine leaves out) is the native one here.
    let mut p = protocol(&cluster, 2.0e-7, 10_000, vec![], Some(field));
    p.bond_damping_ratio = 0.3;
    p.sample_every_steps = 10;
    positions_agree("cluster, bond damping 0.3", &cluster, &p);
}

/// Compressed bonds overlap their discs. LIGGGHTS's granular pair style would add
/// a contact force on top of the bond unless the bonded pair is kept out of its
/// neighbour list: the trajectories agree only if it is.
#[test]
fn compressed_bonds_feel_only_the_bond_not_liggghts_contacts() {
    let cluster = ten_disc_cluster();
    let squeeze = InitialStretch { origin_m: [3.0e-4, 1.7e-4], rate_1_s: [-60.0, -60.0] };
    let p = protocol(&cluster, 2.0e-7, 10_000, vec![], Some(squeeze));
    let (native, _) = run("native", &cluster, &p);
    // The discs do overlap: the test means something.
    let overlapped = native.frames.iter().any(|f| {
        cluster.bonds.iter().any(|b| {
            let (a, c) = (f.position_m[b.i as usize], f.position_m[b.j as usize]);
            let d = ((a[0] - c[0]).powi(2) + (a[1] - c[1]).powi(2)).sqrt();
            d < f.radius_m[b.i as usize] + f.radius_m[b.j as usize] - 1e-7
        })
    });
    assert!(overlapped, "no bonded pair overlapped");
    positions_agree("squeezed cluster", &cluster, &p);
}

#[test]
fn softening_and_breakage_happen_on_the_same_step_on_both_engines() {
    // One bond pulled apart: disc 0 held, disc 1 dragged at 0.05 m/s until the bond snaps.
    let s =
        scene(&[([0.0, 0.0], 1.0e-4), ([2.0e-4, 0.0], 1.0e-4)], &[[0, 1]], &[("held", vec![0]), ("pulled", vec![1])]);
    let motions = vec![
        GroupMotion { group: "held".into(), velocity_m_s: [0.0, 0.0] },
        GroupMotion { group: "pulled".into(), velocity_m_s: [0.05, 0.01] },
    ];
    let mut p = protocol(&s, 1.0e-6, 60_000, motions, None);
    p.frame_every_steps = Some(5000);
    let (native, ns) = run("native", &s, &p);
    let (liggghts, ls) = run("liggghts", &s, &p);
    println!(
        "native: softening at {:?}, break at {:?}; liggghts: {:?}, {:?}",
        ns.first_softening_step, ns.first_break_step, ls.first_softening_step, ls.first_break_step
    );
    assert!(ns.first_softening_step.is_some() && ns.first_break_step.is_some(), "the bond should soften and break");
    assert_eq!(ns.first_softening_step, ls.first_softening_step);
    assert_eq!(ns.first_break_step, ls.first_break_step);
    let states = |r: &Recorder| {
        r.samples.iter().map(|s| (s.bonds.softening, s.bonds.broken_tension + s.bonds.broken_shear)).collect::<Vec<_>>()
    };
    assert_eq!(states(&native), states(&liggghts), "bond state histories differ");
}

/// The cluster's left column held, its right column dragged away until the
/// cluster tears: several bonds soften and break. Events must fall on the
/// same steps, and the discs follow the same paths up to the first break.
#[test]
fn a_ten_disc_cluster_tears_with_the_same_events_on_both_engines() {
    let mut cluster = ten_disc_cluster();
    // Rows of 4, 3 and 4 discs (11 in all, the LAMMPS crosscheck's "ten-disc" patch).
    cluster.groups.insert("held".into(), vec![0, 4, 7]);
    cluster.groups.insert("pulled".into(), vec![3, 6, 10]);
    let motions = vec![
        GroupMotion { group: "held".into(), velocity_m_s: [0.0, 0.0] },
        GroupMotion { group: "pulled".into(), velocity_m_s: [0.2, 0.04] },
    ];
    let mut p = protocol(&cluster, 2.0e-7, 200_000, motions, None);
    p.probes = vec!["pulled".into()];
    // Events are recorded at the step they happen whatever the sampling.
    p.sample_every_steps = 10;
    p.frame_every_steps = Some(5000);
    let (native, ns) = run("native", &cluster, &p);
    let (liggghts, ls) = run("liggghts", &cluster, &p);
    println!(
        "native: softening at {:?}, break at {:?}; liggghts: {:?}, {:?}",
        ns.first_softening_step, ns.first_break_step, ls.first_softening_step, ls.first_break_step
    );
    let broken = |r: &Recorder| r.samples.last().map_or(0, |s| s.bonds.broken_tension + s.bonds.broken_shear);
    assert!(broken(&native) >= 2, "the cluster should tear (broken bonds: {})", broken(&native));
    assert_eq!(ns.first_softening_step, ls.first_softening_step);
    assert_eq!(ns.first_break_step, ls.first_break_step);
    let counts = |r: &Recorder| {
        r.samples.iter().map(|s| (s.bonds.softening, s.bonds.broken_tension, s.bonds.broken_shear)).collect::<Vec<_>>()
    };
    assert_eq!(counts(&native), counts(&liggghts), "bond state histories differ");
    let first_break = ns.first_break_step.unwrap();
    let before = |r: &Recorder| Recorder {
        frames: r.frames.iter().filter(|f| f.step < first_break).cloned().collect(),
        samples: vec![],
    };
    let worst = worst_position_difference(&before(&native), &before(&liggghts), 1.0e-4);
    let overall = worst_position_difference(&native, &liggghts, 1.0e-4);
    println!(
        "tearing cluster: worst position difference before step {first_break} = {worst:.2e} × r, \
         over the whole run (broken bonds' contacts included) {overall:.2e} × r"
    );
    assert!(worst < 1e-9, "positions differ by {worst:e} of a radius before the first break");
}

/// Two unbonded discs meet head-on and obliquely: LIGGGHTS's own granular
/// pair style (hooke/stiffness, tangential history) with the native contact's
/// stiffnesses and friction. Not the same code, so a looser bound.
#[test]
fn unbonded_discs_collide_through_liggghts_granular_contact_like_native() {
    let s = scene(&[([0.0, 0.0], 1.0e-4), ([2.05e-4, 0.4e-4], 1.0e-4)], &[], &[]);
    let mut p = protocol(&s, 1.0e-7, 4_000, vec![], None);
    p.initial_velocity_m_s = vec![[0.5, 0.0], [-0.5, 0.0]];
    p.local_damping = 0.0;
    p.frame_every_steps = Some(100);
    let (native, _) = run("native", &s, &p);
    let (liggghts, _) = run("liggghts", &s, &p);
    // They must have touched: the velocities change.
    let last = native.frames.last().unwrap();
    assert!(last.velocity_m_s[0][0] < 0.4, "the discs did not collide: {:?}", last.velocity_m_s);
    let worst = worst_position_difference(&native, &liggghts, 1.0e-4);
    let dv = last
        .velocity_m_s
        .iter()
        .zip(&liggghts.frames.last().unwrap().velocity_m_s)
        .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    println!("collision: worst position difference {worst:.2e} × r, final velocity difference {dv:.2e} m/s");
    assert!(worst < 1e-3, "positions differ by {worst:e} of a radius");
    assert!(dv < 1e-2 * 0.5, "final velocities differ by {dv:e} m/s");
}

#[test]
fn a_liggghts_error_is_reported_with_liggghts_own_message_and_the_caller_survives() {
    use_worker();
    let s = scene(&[([0.0, 0.0], 1.0e-4), ([2.0e-4, 0.0], 1.0e-4)], &[[0, 1]], &[]);
    // LIGGGHTS refuses a negative neighbour skin with an ERROR and exits its process.
    let mut p = protocol(&s, 1.0e-7, 10, vec![], None);
    p.skin_m = -1.0;
    let dir = tempfile::tempdir().unwrap();
    let mut e = engine::create(
        "liggghts",
        &EngineOptions { threads: None, workdir: Some(dir.path().to_path_buf()), mpi_ranks: None },
    )
    .unwrap();
    let err = e.run(&s, &p, &mut Recorder::default()).expect_err("LIGGGHTS must fail").to_string();
    println!("{err}");
    assert!(err.contains("ERROR") && err.contains("neighbor"), "{err}");
    assert!(dir.path().join("ut.in").exists(), "the filled-in input is kept for the user");
}

#[test]
fn a_blow_up_on_liggghts_is_detected_reported_and_the_caller_survives() {
    use_worker();
    let s = ten_disc_cluster();
    // Far above the critical timestep (about 1e-6 s here): the cluster explodes.
    let field = InitialStretch { origin_m: [0.0, 0.0], rate_1_s: [40.0, -25.0] };
    let mut p = protocol(&s, 1.0e-3, 10_000, vec![], Some(field));
    p.local_damping = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().to_path_buf()), mpi_ranks: None };
    let mut e = engine::create("liggghts", &options).unwrap();
    let err = e.run(&s, &p, &mut Recorder::default()).expect_err("the blow-up must be caught").to_string();
    println!("{err}");
    assert!(err.contains("numerical instability") && err.contains("critical timestep"), "{err}");
}

#[test]
fn more_than_one_mpi_rank_is_refused_with_a_reason() {
    let options = EngineOptions { threads: None, workdir: None, mpi_ranks: Some(2) };
    let err = engine::create("liggghts", &options).err().expect("serial-only").to_string();
    assert!(err.contains("serial-only") && err.contains("--mpi 2"), "{err}");
    assert!(engine::create("liggghts", &EngineOptions { mpi_ranks: Some(1), ..options }).is_ok());
}

#[test]
fn a_group_naming_a_missing_particle_is_an_error_not_a_crash() {
    use_worker();
    let s = scene(&[([0.0, 0.0], 1.0e-4), ([2.0e-4, 0.0], 1.0e-4)], &[[0, 1]], &[("held", vec![5])]);
    let p = protocol(&s, 1.0e-7, 10, vec![GroupMotion { group: "held".into(), velocity_m_s: [0.0, 0.0] }], None);
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().to_path_buf()), mpi_ranks: None };
    let err = engine::create("liggghts", &options).unwrap().run(&s, &p, &mut Recorder::default()).unwrap_err();
    assert!(err.to_string().contains("group `held` names particle 5"), "{err}");
}
