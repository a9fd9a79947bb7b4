//! Native against LIGGGHTS on small bonded systems, before and through bond
//! failure. Built only with `--features liggghts`.
#![cfg(feature = "liggghts")]

mod common;

use common::small_systems::*;

use gepdem::engine::{self, EngineOptions, GroupMotion, InitialStretch, Protocol};
use gepdem::scene::Scene;

fn positions_agree(name: &str, s: &Scene, p: &Protocol) -> f64 {
    let (native, ns) = run("native", s, p);
    let (liggghts, ls) = run("liggghts", s, p);
    assert!(ns.first_break_step.is_none() && ls.first_break_step.is_none(), "{name}: a bond broke");
    let worst = worst_position_difference(&native, &liggghts, 1.0e-4);
    println!("{name}: worst position difference over {} steps = {worst:.2e} × r", p.max_steps);
    assert!(worst < 1e-9, "{name}: positions differ by {worst:e} of a radius");
    worst
}

/// The void-growth law reads each disc's fitted deformation, which the
/// LIGGGHTS callback gathers as the native solver does.
#[test]
fn the_void_growth_law_follows_the_same_trajectory_on_both_engines() {
    assert_the_void_growth_law_agrees_with_native("liggghts");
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

/// A DCB load pin is carried on its path but passes no moment.
#[test]
fn a_freely_turning_pin_follows_the_same_trajectory_on_both_engines() {
    assert_a_freely_turning_pin_agrees_with_native("liggghts");
}

#[test]
fn softening_and_breakage_happen_on_the_same_step_on_both_engines() {
    assert_one_bond_softens_and_breaks_on_the_same_steps_as_native("liggghts");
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
    assert_an_engine_error_comes_back_with_its_own_message("liggghts");
}

#[test]
fn a_blow_up_on_liggghts_is_detected_reported_and_the_caller_survives() {
    assert_a_blow_up_is_caught_and_reported("liggghts");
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

#[test]
fn a_speed_up_of_the_motions_follows_the_same_trajectory_on_both_engines() {
    assert_a_speed_up_agrees_with_native("liggghts");
}
