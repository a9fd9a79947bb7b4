//! Native against LAMMPS on small bonded systems, before and through bond
//! failure. Built only with `--features lammps`.
#![cfg(feature = "lammps")]

mod common;

use common::small_systems::*;

use gepdem::engine::{self, EngineOptions, Frame, GroupMotion, InitialStretch};
use gepdem::scene::{Scene, SceneParticle};
use native_dem::laws::{BondLaw, SoftBondParams};

#[test]
fn two_and_ten_disc_systems_follow_the_same_trajectories_before_any_bond_breaks() {
    let pair = scene(&[([0.0, 0.0], 1.0e-4), ([1.6e-4, 1.5e-4], 1.3e-4)], &[[0, 1]], &[]);
    let cluster = ten_disc_cluster();
    for (name, s) in [("pair", pair), ("cluster", cluster)] {
        let field = InitialStretch { origin_m: [0.0, 0.0], rate_1_s: [40.0, -25.0] };
        let p = protocol(&s, 2.0e-7, 10_000, vec![], Some(field));
        let (native, ns) = run("native", &s, &p);
        let (lammps, ls) = run("lammps", &s, &p);
        assert!(ns.first_break_step.is_none() && ls.first_break_step.is_none(), "{name}: a bond broke");
        let worst = worst_position_difference(&native, &lammps, 1.0e-4);
        println!("{name}: worst position difference over 10⁴ steps = {worst:.2e} × r");
        assert!(worst < 1e-9, "{name}: positions differ by {worst:e} of a radius");
    }
}

/// The optional extensions of the soft bond (compression stiffening κ and
/// large-strain tension stiffening h) on the bonds of the same two systems:
/// both engines evaluate them through the one law, so the trajectories still agree.
#[test]
fn compression_and_tension_stiffening_follow_the_same_trajectories_on_both_engines() {
    let stiffened = SoftBondParams { compression_ratio: 5.0, tension_stiffening: 2.0, ..table4() };
    let pair = scene(&[([0.0, 0.0], 1.0e-4), ([1.6e-4, 1.5e-4], 1.3e-4)], &[[0, 1]], &[]);
    let cluster = ten_disc_cluster();
    for (name, paper) in [("pair", pair), ("cluster", cluster)] {
        let s = Scene { bond_materials: vec![stiffened], ..paper.clone() };
        let field = InitialStretch { origin_m: [0.0, 0.0], rate_1_s: [40.0, -25.0] };
        let p = protocol(&s, 2.0e-7, 10_000, vec![], Some(field));
        let (native, ns) = run("native", &s, &p);
        let (lammps, ls) = run("lammps", &s, &p);
        assert!(ns.first_break_step.is_none() && ls.first_break_step.is_none(), "{name}: a bond broke");
        // The extensions must matter here, or agreement would prove nothing about them.
        let (unextended, _) = run("native", &paper, &p);
        let effect = worst_position_difference(&native, &unextended, 1.0e-4);
        let worst = worst_position_difference(&native, &lammps, 1.0e-4);
        println!(
            "{name} (κ = 5, h = 2): worst position difference over 10⁴ steps = {worst:.2e} × r; \
             the extensions moved it by {effect:.2e} × r"
        );
        // A thousand times the agreement asked for below.
        assert!(effect > 1e-6, "{name}: the extensions changed the trajectory by only {effect:e} of a radius");
        assert!(worst < 1e-9, "{name}: positions differ by {worst:e} of a radius");
    }
}

/// The void-growth law reads each disc's fitted deformation, which LAMMPS's
/// bond style gathers as the native solver does.
#[test]
fn the_void_growth_law_follows_the_same_trajectory_on_both_engines() {
    assert_the_void_growth_law_agrees_with_native("lammps");
}

/// Under MPI the bond style would fit a boundary atom from part of its bonds:
/// the engine refuses before starting LAMMPS, and says what to do.
#[test]
fn the_void_growth_law_is_refused_on_several_mpi_ranks_with_the_reason() {
    let law = SoftBondParams { law: BondLaw::VoidGrowth, dilatation_sensitivity: 3.0, ..table4() };
    let s = Scene { bond_materials: vec![law], ..ten_disc_cluster() };
    let p = protocol(&s, 2.0e-7, 10, vec![], None);
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().join("engine")), mpi_ranks: Some(2) };
    let error = engine::create("lammps", &options).unwrap().run(&s, &p, &mut Recorder::default()).unwrap_err();
    let message = error.to_string();
    for needle in ["--mpi 2", "void_growth", "without --mpi"] {
        assert!(message.contains(needle), "`{needle}` missing from: {message}");
    }
}

/// A DCB load pin is carried on its path but passes no moment.
#[test]
fn a_freely_turning_pin_follows_the_same_trajectory_on_both_engines() {
    assert_a_freely_turning_pin_agrees_with_native("lammps");
}

#[test]
fn softening_and_breakage_happen_on_the_same_step_on_both_engines() {
    assert_one_bond_softens_and_breaks_on_the_same_steps_as_native("lammps");
}

#[test]
fn a_lammps_error_is_reported_with_lammps_own_message_and_the_caller_survives() {
    assert_an_engine_error_comes_back_with_its_own_message("lammps");
}

#[test]
fn crosscheck_command_writes_its_table_and_fails_beyond_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_gepdem"))
            .args(["crosscheck", "--test", "ut", "--engines", "native,lammps", "--out", out])
            .args([
                "--set",
                "length_mm=6",
                "--set",
                "width_mm=2",
                "--set",
                "gauge_length_mm=3",
                "--set",
                "max_strain=0.3",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let ok = run(&[]);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("crosscheck.json")).unwrap()).unwrap();
    assert_eq!(record["all_within_tolerance"], true);
    assert_eq!(record["differences"].as_array().unwrap().len(), 5);
    assert!(dir.path().join("crosscheck.svg").exists());
    // No two engines sum forces in the same order: a zero tolerance must trip.
    let strict = run(&["--tolerance", "secant_modulus_mpa=0"]);
    assert_eq!(strict.status.code(), Some(1), "{}", String::from_utf8_lossy(&strict.stderr));
    let bad = run(&["--tolerance", "stiffness=0.1"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("bad --tolerance `stiffness=0.1`"));
}

/// A bonded cluster that travels across the middle of a box pinned by two
/// fixed anchors, so that under `mpirun -np 2` its atoms (and the bond
/// history they carry) migrate from one rank to the other while the bonds
/// soften. Its trajectory must match the native engine's.
#[test]
fn bond_history_survives_migration_between_two_mpi_ranks() {
    let mut cluster = ten_disc_cluster();
    let weak = SoftBondParams { ref_strength_pa: 2.0e4, ..table4() };
    cluster.bond_materials = vec![weak];
    for p in &mut cluster.particles {
        p.position_m[0] += 1.5e-4;
    }
    let n = cluster.particles.len() as u32;
    let y = cluster.particles[0].position_m[1];
    for x in [0.0, 1.2e-3] {
        cluster.particles.push(SceneParticle { position_m: [x, y], radius_m: 1.0e-4, density_kg_m3: 1400.0 });
    }
    cluster.groups.insert("anchors".into(), vec![n, n + 1]);
    let field = InitialStretch { origin_m: [-2.0e-2, 0.0], rate_1_s: [10.0, -5.0] };
    let motions = vec![GroupMotion { group: "anchors".into(), velocity_m_s: [0.0, 0.0] }];
    let mut p = protocol(&cluster, 2.0e-7, 10_000, motions, Some(field));
    p.sample_every_steps = 100;
    // Local damping opposes every velocity component, so it would stop the translation.
    p.local_damping = 0.0;
    let (native, ns) = run("native", &cluster, &p);
    let dir = tempfile::tempdir().unwrap();
    let options = EngineOptions { threads: None, workdir: Some(dir.path().join("engine")), mpi_ranks: Some(2) };
    let mut e = engine::create("lammps", &options).unwrap();
    let mut lammps = Recorder::default();
    e.run(&cluster, &p, &mut lammps).unwrap();
    let log = std::fs::read_to_string(dir.path().join("engine/log.lammps")).unwrap();
    assert!(log.contains("on 2 procs"), "LAMMPS did not run on two ranks");
    // LAMMPS splits the (shrink-wrapped) box in two along x: the cluster must
    // start left of the middle and end right of it.
    let centre_x = |f: &Frame| f.position_m[..n as usize].iter().map(|p| p[0]).sum::<f64>() / n as f64;
    let box_middle = |f: &Frame| {
        let (lo, hi) =
            f.position_m.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[0]), b.max(p[0])));
        0.5 * (lo + hi)
    };
    let (first, last) = (&native.frames[0], native.frames.last().unwrap());
    let (start, end) = (centre_x(first), centre_x(last));
    assert!(
        start < box_middle(first) && end > box_middle(last),
        "the cluster must cross the middle of the box: {start} → {end}"
    );
    assert!(ns.first_softening_step.is_some(), "the bonds should soften on the way");
    let softening = |r: &Recorder| r.samples.iter().map(|s| s.bonds.softening).collect::<Vec<_>>();
    assert_eq!(softening(&native), softening(&lammps), "softening histories differ");
    let worst = worst_position_difference(&native, &lammps, 1.0e-4);
    println!(
        "migrating cluster on 2 ranks: worst position difference {worst:.2e} × r, centre {start:.2e} → {end:.2e} m"
    );
    assert!(worst < 1e-9, "positions differ by {worst:e} of a radius");
}

/// `gepdem simulate --engine lammps` on a 6 mm × 2 mm UT specimen into `out`; returns the binary.
fn small_lammps_ut(out: &std::path::Path, max_strain: f64) -> &'static str {
    let gepdem = env!("CARGO_BIN_EXE_gepdem");
    let run = std::process::Command::new(gepdem)
        .args(["simulate", "--engine", "lammps", "--set", "length_mm=6", "--set", "width_mm=2"])
        .args(["--set", "gauge_length_mm=3", "--set", &format!("max_strain={max_strain}"), "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    gepdem
}

#[test]
fn the_saved_lammps_input_reruns_with_lammps_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let gepdem = small_lammps_ut(&out, 0.1);
    let script = out.join("engine/ut.in");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("bond_style      gepdem/soft") && text.contains("pair_style      gepdem/contact"));
    // A user reruns it by hand: uncomment the run line the script ends with.
    let rerun = out.join("engine/rerun.in");
    std::fs::write(&rerun, text.replace("# To rerun by hand: run", "run")).unwrap();
    let again = std::process::Command::new(gepdem).arg("lammps-run").arg(&rerun).output().unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let log = std::fs::read_to_string(out.join("engine/log.rerun.lammps")).unwrap();
    assert!(log.contains("Loop time"), "the rerun did not run: {log}");
}

#[test]
fn a_blow_up_on_lammps_is_detected_reported_and_the_caller_survives() {
    assert_a_blow_up_is_caught_and_reported("lammps");
}

#[test]
fn lost_atoms_in_an_edited_input_give_lammps_error_and_a_non_zero_exit() {
    // The engine's own inputs use shrink-wrapped boundaries, so LAMMPS cannot lose
    // atoms there. A user who edits the saved input to fixed walls and fires the
    // specimen out of the box gets LAMMPS's error and a failing exit status.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let gepdem = small_lammps_ut(&out, 0.05);
    let text = std::fs::read_to_string(out.join("engine/ut.in")).unwrap();
    let edited = text.replace("boundary        s s p", "boundary        f f p")
        + "velocity        all set 50.0 0.0 0.0\nrun 1000\n";
    let script = out.join("engine/lost.in");
    std::fs::write(&script, edited).unwrap();
    let again = std::process::Command::new(gepdem).arg("lammps-run").arg(&script).output().unwrap();
    let screen = String::from_utf8_lossy(&again.stdout);
    assert!(!again.status.success(), "LAMMPS should have stopped");
    // Either LAMMPS's own check or the bond style, whichever sees it first, names the loss.
    assert!(
        screen.contains("ERROR") && (screen.contains("Lost atoms") || screen.contains("lost from the box")),
        "{screen}"
    );
}

#[test]
fn a_speed_up_of_the_motions_follows_the_same_trajectory_on_both_engines() {
    assert_a_speed_up_agrees_with_native("lammps");
}
