//! Small bonded systems run on native and on an external engine, for the
//! LAMMPS and LIGGGHTS crosscheck tests.
#![allow(dead_code)]

use std::collections::BTreeMap;

use gepdem::engine::{
    self, Control, EngineOptions, Frame, GroupMotion, InitialStretch, Observer, Protocol, RunSummary, Sample, SpeedUp,
};
use gepdem::scene::{ContactMaterial, Scene, SceneBond, SceneParticle};
use native_dem::laws::{BondLaw, SoftBondParams};

/// The paper's Table 4 soft bond, as the embedded defaults carry it.
pub fn table4() -> SoftBondParams {
    gepdem::config::defaults().material.soft_bond()
}

pub fn scene(points: &[([f64; 2], f64)], bonds: &[[u32; 2]], groups: &[(&str, Vec<u32>)]) -> Scene {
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
pub struct Recorder {
    pub frames: Vec<Frame>,
    pub samples: Vec<Sample>,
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

/// The LAMMPS worker is the gepdem binary and the LIGGGHTS worker its own
/// binary, not this test harness.
pub fn use_worker() {
    std::env::set_var("GEPDEM_BIN", env!("CARGO_BIN_EXE_gepdem"));
    if let Some(worker) = option_env!("CARGO_BIN_EXE_gepdem-liggghts-worker") {
        std::env::set_var("GEPDEM_LIGGGHTS_WORKER", worker);
    }
}

pub fn run(name: &str, scene: &Scene, protocol: &Protocol) -> (Recorder, RunSummary) {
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

pub fn protocol(
    scene: &Scene,
    timestep_s: f64,
    steps: u64,
    motions: Vec<GroupMotion>,
    stretch: Option<InitialStretch>,
) -> Protocol {
    Protocol {
        label: "ut".into(),
        timestep_s,
        mass_scale: 1.0,
        inertia_scale: vec![1.0; scene.particles.len()],
        local_damping: 0.7,
        bond_damping_ratio: 0.0,
        skin_m: 3e-5,
        motions,
        speed_up: None,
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

pub fn worst_position_difference(a: &Recorder, b: &Recorder, scale: f64) -> f64 {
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
pub fn ten_disc_cluster() -> Scene {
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

/// The ten-disc cluster with disc 0 carried sideways as a load pin while
/// disc 3, at the other end of the bottom row, is held: when `turning`, the
/// pin's spin follows its torque (a DCB pin), otherwise it keeps its initial
/// rate (zero). The bonds bend, so the pin feels a torque either way.
pub fn pinned_cluster(turning: bool) -> (Scene, Protocol) {
    let mut s = ten_disc_cluster();
    s.groups.insert("pin".into(), vec![0]);
    s.groups.insert("held".into(), vec![3]);
    let motions = vec![
        GroupMotion { group: "pin".into(), velocity_m_s: [0.0, 0.01] },
        GroupMotion { group: "held".into(), velocity_m_s: [0.0, 0.0] },
    ];
    let mut p = protocol(&s, 2.0e-7, 10_000, motions, None);
    if turning {
        p.turning_freely = vec!["pin".into()];
    }
    (s, p)
}

/// Runs `pinned_cluster` on native and on `engine`, turning freely and not:
/// the engines agree to 1e-9 of a radius, and turning freely changes the
/// trajectory by more than a thousand times that, so the agreement is about it.
pub fn assert_a_freely_turning_pin_agrees_with_native(engine: &str) {
    let (s, p) = pinned_cluster(true);
    let (native, ns) = run("native", &s, &p);
    let (other, os) = run(engine, &s, &p);
    assert!(ns.first_break_step.is_none() && os.first_break_step.is_none(), "a bond broke");
    let (s_held, p_held) = pinned_cluster(false);
    let (held, _) = run("native", &s_held, &p_held);
    let effect = worst_position_difference(&native, &held, 1.0e-4);
    let worst = worst_position_difference(&native, &other, 1.0e-4);
    println!(
        "pin turning freely: worst position difference native–{engine} over 10⁴ steps = {worst:.2e} × r; \
         turning freely moved the cluster by {effect:.2e} × r"
    );
    assert!(effect > 1e-6, "turning freely changed the trajectory by only {effect:e} of a radius");
    assert!(worst < 1e-9, "positions differ by {worst:e} of a radius");
}

/// `pinned_cluster` with the motions' speed tripled over steps 2000–6000 of
/// 10⁴, turning freely and not, on native and on `engine`: the pin ends where
/// the schedule's travel puts it, the engines agree to 1e-9 of a radius, and
/// the speed-up moves the cluster by more than a thousand times that.
pub fn assert_a_speed_up_agrees_with_native(engine: &str) {
    for turning in [false, true] {
        let (s, constant) = pinned_cluster(turning);
        let speed_up = SpeedUp { from_step: 2000, to_step: 6000, factor: 3.0 };
        let p = Protocol { speed_up: Some(speed_up), ..constant.clone() };
        let (native, _) = run("native", &s, &p);
        let (other, _) = run(engine, &s, &p);
        let (steady, _) = run("native", &s, &constant);
        let effect = worst_position_difference(&native, &steady, 1.0e-4);
        let worst = worst_position_difference(&native, &other, 1.0e-4);
        let expected_y = s.particles[0].position_m[1] + 0.01 * p.timestep_s * speed_up.travel(p.max_steps);
        for (name, r) in [("native", &native), (engine, &other)] {
            let y = r.frames.last().unwrap().position_m[0][1];
            assert!(
                ((y - expected_y) / 1.0e-4).abs() < 1e-9,
                "{name}, turning {turning}: the pin ends at y = {y:e} m, the schedule says {expected_y:e} m"
            );
        }
        println!(
            "speed-up ×3, pin turning {turning}: worst position difference native–{engine} {worst:.2e} × r; \
             the speed-up moved the cluster by {effect:.2e} × r"
        );
        assert!(effect > 1e-6, "the speed-up changed the trajectory by only {effect:e} of a radius");
        assert!(worst < 1e-9, "positions differ by {worst:e} of a radius");
    }
}

/// One bond pulled apart (disc 0 held, disc 1 dragged at 0.05 m/s until the
/// bond snaps) on native and on `engine`: the first softening and the break
/// fall on the same steps, and the bond states agree at every sample.
pub fn assert_one_bond_softens_and_breaks_on_the_same_steps_as_native(engine: &str) {
    let s =
        scene(&[([0.0, 0.0], 1.0e-4), ([2.0e-4, 0.0], 1.0e-4)], &[[0, 1]], &[("held", vec![0]), ("pulled", vec![1])]);
    let motions = vec![
        GroupMotion { group: "held".into(), velocity_m_s: [0.0, 0.0] },
        GroupMotion { group: "pulled".into(), velocity_m_s: [0.05, 0.01] },
    ];
    let mut p = protocol(&s, 1.0e-6, 60_000, motions, None);
    p.frame_every_steps = Some(5000);
    let (native, ns) = run("native", &s, &p);
    let (other, os) = run(engine, &s, &p);
    println!(
        "native: softening at {:?}, break at {:?}; {engine}: {:?}, {:?}",
        ns.first_softening_step, ns.first_break_step, os.first_softening_step, os.first_break_step
    );
    assert!(ns.first_softening_step.is_some() && ns.first_break_step.is_some(), "the bond should soften and break");
    assert_eq!(ns.first_softening_step, os.first_softening_step);
    assert_eq!(ns.first_break_step, os.first_break_step);
    let states = |r: &Recorder| {
        r.samples.iter().map(|s| (s.bonds.softening, s.bonds.broken_tension + s.bonds.broken_shear)).collect::<Vec<_>>()
    };
    assert_eq!(states(&native), states(&other), "bond state histories differ");
}

/// A negative neighbour skin, which LAMMPS and LIGGGHTS refuse with an ERROR
/// that ends their process: the error comes back with the engine's own
/// message, the caller survives, and the filled-in input is kept for the user.
pub fn assert_an_engine_error_comes_back_with_its_own_message(engine: &str) {
    use_worker();
    let s = scene(&[([0.0, 0.0], 1.0e-4), ([2.0e-4, 0.0], 1.0e-4)], &[[0, 1]], &[]);
    let mut p = protocol(&s, 1.0e-7, 10, vec![], None);
    p.skin_m = -1.0;
    let dir = tempfile::tempdir().unwrap();
    let mut e = engine::create(
        engine,
        &EngineOptions { threads: None, workdir: Some(dir.path().to_path_buf()), mpi_ranks: None },
    )
    .unwrap();
    let err = e.run(&s, &p, &mut Recorder::default()).expect_err("the engine must fail").to_string();
    println!("{err}");
    assert!(err.contains("ERROR") && err.contains("neighbor"), "{err}");
    assert!(dir.path().join("ut.in").exists(), "the filled-in input is kept for the user");
}

/// The ten-disc cluster stretched at a timestep far above its critical one
/// (about 1e-6 s) and undamped, so it explodes: the engine's run returns the
/// instability, named as such, and the caller survives.
pub fn assert_a_blow_up_is_caught_and_reported(engine: &str) {
    use_worker();
    let s = ten_disc_cluster();
    let field = InitialStretch { origin_m: [0.0, 0.0], rate_1_s: [40.0, -25.0] };
    let mut p = protocol(&s, 1.0e-3, 10_000, vec![], Some(field));
    p.local_damping = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().to_path_buf()), mpi_ranks: None };
    let mut e = engine::create(engine, &options).unwrap();
    let err = e.run(&s, &p, &mut Recorder::default()).expect_err("the blow-up must be caught").to_string();
    println!("{err}");
    assert!(err.contains("numerical instability") && err.contains("critical timestep"), "{err}");
}

/// The void-growth law on a ringing, dilating ten-disc cluster whose bonds
/// soften, on native and on `engine`: the law moves the trajectory, and the
/// engines agree to 1e-9 of a radius with the same softening history.
pub fn assert_the_void_growth_law_agrees_with_native(engine: &str) {
    // Weak enough that the cluster's ringing (a few 1e-8 m) takes the bonds past onset.
    let weak = SoftBondParams { ref_strength_pa: 4.0e2, ..table4() };
    let void_growth = SoftBondParams { law: BondLaw::VoidGrowth, dilatation_sensitivity: 10.0, ..weak };
    let soft = Scene { bond_materials: vec![weak], ..ten_disc_cluster() };
    let s = Scene { bond_materials: vec![void_growth], ..soft.clone() };
    let field = InitialStretch { origin_m: [0.0, 0.0], rate_1_s: [30.0, 30.0] };
    let mut p = protocol(&s, 2.0e-7, 10_000, vec![], Some(field));
    p.sample_every_steps = 100;
    let (native, ns) = run("native", &s, &p);
    let (other, _) = run(engine, &s, &p);
    assert!(ns.first_softening_step.is_some(), "the bonds should soften, or the law is never exercised");
    let (paper, _) = run("native", &soft, &p);
    let effect = worst_position_difference(&native, &paper, 1.0e-4);
    let worst = worst_position_difference(&native, &other, 1.0e-4);
    println!("void_growth cluster on {engine}: worst position difference {worst:.2e} × r; the law moved it by {effect:.2e} × r");
    assert!(effect > 1e-6, "the law changed the trajectory by only {effect:e} of a radius");
    let softening = |r: &Recorder| r.samples.iter().map(|s| s.bonds.softening).collect::<Vec<_>>();
    assert_eq!(softening(&native), softening(&other), "softening histories differ");
    assert!(worst < 1e-9, "positions differ by {worst:e} of a radius");
}
