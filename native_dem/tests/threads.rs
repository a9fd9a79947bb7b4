//! The solver gives the same trajectory, bit for bit, whatever the thread
//! count. One thread adds each interaction's kick straight onto its discs;
//! on several, each thread does so for the discs of its slab, and the discs
//! along a cut get theirs in interaction order once all are done. The block
//! here is large enough that every stage takes its threaded path on two
//! threads.

mod common;

use native_dem::dim::{self, Vect};
use native_dem::laws::{BondState, BreakRule, SoftBondParams};
use native_dem::{BondEvent, ContactModel, Particles, Solver, SolverSettings};

const COLUMNS: usize = 60;
const ROWS: usize = 50;

/// A quickly softening bond, so that the pull breaks some within the run.
fn params() -> SoftBondParams {
    SoftBondParams { softening_factor: 2.0, ..common::table4(BreakRule::Gamma) }
}

/// A hexagonal block of discs of two sizes, bonded to most of their touching
/// neighbours, its bottom row held and its top row pulled up and sideways.
fn pulled_block() -> Solver {
    let r = 1.0e-4;
    let mut p = Particles::default();
    for row in 0..ROWS {
        for column in 0..COLUMNS {
            // Sites 1.98 r apart: the neighbours left unbonded press on each other.
            let x = (2 * column + row % 2) as f64 * 0.99 * r;
            let y = row as f64 * 3f64.sqrt() * 0.99 * r;
            // Slightly smaller discs on every third site: unequal levers, and gaps for contacts.
            let radius = if (row + column) % 3 == 0 { 0.9 * r } else { r };
            p.push(Vect::new(x, y), radius, dim::particle_mass(1400.0, radius));
        }
    }
    let bonds = common::bond_most_neighbours(&p, &params(), 2.01 * r);
    for column in 0..COLUMNS {
        let (bottom, top) = (column, (ROWS - 1) * COLUMNS + column);
        p.prescribed[bottom] = true;
        p.prescribed[top] = true;
        p.velocity[top] = Vect::new(3.0, 15.0);
    }
    let settings = SolverSettings {
        timestep_s: 2.0e-7,
        local_damping: 0.1,
        // Reaches the second neighbours: thousands of contact candidates.
        skin_m: 1.6 * r,
        contact: ContactModel { bond: params(), friction: 0.5 },
        max_step_fraction_of_radius: 1.0,
        energy_check_every: 100,
    };
    Solver::new(p, bonds, settings)
}

type Run = (Vec<Vect>, Vec<f64>, Vec<BondEvent>, usize, usize);

fn run_on(threads: usize, steps: usize) -> Run {
    run_with(threads, steps, Solver::step)
}

fn run_with(threads: usize, steps: usize, step: fn(&mut Solver) -> Result<(), native_dem::StepError>) -> Run {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut solver = pulled_block();
        let mut events = Vec::new();
        let (mut most_contacts, mut most_touching) = (0, 0);
        for _ in 0..steps {
            step(&mut solver).expect("stable step");
            events.extend(solver.take_events());
            most_contacts = most_contacts.max(solver.contacts.pair.len());
            most_touching = most_touching.max(solver.contacts.overlap.iter().filter(|&&o| o > 0.0).count());
        }
        (solver.particles.position.clone(), solver.particles.spin.clone(), events, most_contacts, most_touching)
    })
}

#[test]
fn a_pulled_block_follows_the_same_trajectory_on_one_two_and_three_threads() {
    let steps = 3000;
    let (x1, w1, e1, contacts, touching) = run_on(1, steps);
    let (x2, w2, e2, ..) = run_on(2, steps);
    let broken = e1.iter().filter(|e| e.state.is_broken()).count();
    let softened = e1.iter().filter(|e| e.state == BondState::Softening).count();
    assert!(
        x1.len() > 2048 && contacts > 2048,
        "too small for the threaded path: {} discs, {contacts} contacts",
        x1.len()
    );
    assert!(touching > 0, "no contact ever touched");
    assert!(
        broken > 0 && softened > broken,
        "the pull should soften and break bonds: {softened} softened, {broken} broken"
    );
    assert_eq!(e1, e2, "bond events differ between one and two threads");
    let differ =
        x1.iter().zip(&x2).filter(|(a, b)| a != b).count() + w1.iter().zip(&w2).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} positions or spins differ between one and two threads");
    // Three slabs: two cuts, and discs near both merge kicks from three shares.
    let (x3, w3, e3, ..) = run_on(3, steps);
    assert_eq!(e1, e3, "bond events differ between one and three threads");
    let differ =
        x1.iter().zip(&x3).filter(|(a, b)| a != b).count() + w1.iter().zip(&w3).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} positions or spins differ between one and three threads");
}

/// However the discs split between two threads (here pinned unequal, and
/// changed twice midway so that the bonds are shared out again with their
/// histories), the trajectory is the one-thread trajectory, bit for bit.
#[test]
fn an_unequal_split_between_two_threads_changes_no_bit() {
    let steps = 3000;
    let (x1, w1, e1, ..) = run_on(1, steps);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let (x2, w2, e2, splits) = pool.install(|| {
        let mut solver = pulled_block();
        let (mut events, mut splits) = (Vec::new(), Vec::new());
        for step in 0..steps {
            match step {
                0 => solver.pin_thread_split(Some(&[0.3, 0.7])),
                1100 => solver.pin_thread_split(Some(&[3.0, 2.0])),
                2200 => solver.pin_thread_split(None),
                _ => {}
            }
            solver.step().expect("stable step");
            events.extend(solver.take_events());
            if step % 1100 == 10 {
                splits.push(solver.thread_split().to_vec());
            }
        }
        (solver.particles.position.clone(), solver.particles.spin.clone(), events, splits)
    });
    assert!(
        (splits[0][0] - 0.3).abs() < 1e-12 && (splits[1][0] - 0.6).abs() < 1e-12,
        "the pinned splits were not taken: {splits:?}"
    );
    assert!(e1.iter().any(|e| e.state.is_broken()), "the pull should break bonds");
    assert_eq!(e1, e2, "bond events differ between one thread and two split unequally");
    let differ =
        x1.iter().zip(&x2).filter(|(a, b)| a != b).count() + w1.iter().zip(&w2).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} positions or spins differ between one thread and two split unequally");
}

/// The step this CPU runs (with AVX2 where it has it: the bond stage four
/// bonds per instruction) against the step any x86-64 CPU runs, on one
/// thread and on two (whose shares choose their instructions apart).
#[test]
fn the_step_for_this_cpu_follows_the_portable_step_bit_for_bit() {
    let steps = 3000;
    for threads in [1, 2] {
        let (x1, w1, e1, ..) = run_on(threads, steps);
        let (x0, w0, e0, ..) = run_with(threads, steps, portable_step);
        assert!(e0.iter().any(|e| e.state.is_broken()), "the pull should break bonds");
        assert_eq!(e0, e1, "{threads} threads: bond events differ");
        let differ =
            x0.iter().zip(&x1).filter(|(a, b)| a != b).count() + w0.iter().zip(&w1).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "{threads} threads: {differ} positions or spins differ");
    }
}

fn portable_step(solver: &mut Solver) -> Result<(), native_dem::StepError> {
    solver.use_portable_instructions();
    solver.step()
}

/// The time by stage accounts for the steps' wall time (the clock reads
/// between stages miss little of it), and only a team waits.
#[test]
fn the_time_by_stage_adds_up_to_the_steps_wall_time() {
    let steps = 400;
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let (wall, time) = pool.install(|| {
            let mut solver = pulled_block();
            let start = std::time::Instant::now();
            for _ in 0..steps {
                solver.step().expect("stable step");
            }
            (start.elapsed().as_secs_f64(), solver.time_by_stage())
        });
        assert_eq!(time.steps, steps as u64);
        let total = time.total_s();
        assert!(total <= wall && total > 0.9 * wall, "{threads} threads: stages {total:.4} s of {wall:.4} s: {time:?}");
        assert!(time.forces_s > time.kick_and_drift_s, "{threads} threads: the forces cost the most: {time:?}");
        assert!(time.neighbour_update_s > 0.0, "{threads} threads: the first step rebuilds: {time:?}");
        if threads == 1 {
            assert_eq!((time.waiting_for_threads_s, time.helper_items_run_by_caller), (0.0, 0), "{time:?}");
        } else {
            assert!(time.waiting_for_threads_s < total, "{time:?}");
        }
    }
}

/// The strain energy, its bonds' part taken several bonds per instruction
/// from the threads' shares, has the bits of each bond's law taken alone,
/// from the first step through softening and breaking, on one and two threads.
#[test]
fn the_packed_strain_energy_has_the_bits_of_one_bond_at_a_time() {
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut solver = pulled_block();
            let mut broken = 0;
            for step in 0..3000 {
                solver.step().expect("stable step");
                broken += solver.take_events().iter().filter(|e| e.state.is_broken()).count();
                if step % 250 == 0 || step == 2999 {
                    let (packed, alone) = (solver.strain_energy(), solver.strain_energy_one_bond_at_a_time());
                    assert!(alone > 0.0, "{threads} threads, step {step}: no energy stored");
                    assert_eq!(
                        packed.to_bits(),
                        alone.to_bits(),
                        "{threads} threads, step {step}: {packed} against {alone}"
                    );
                }
            }
            assert!(broken > 0, "{threads} threads: the pull should break bonds");
        });
    }
}

/// A solver moved onto more threads part way through shares its bonds out
/// again, and their histories go with them: it follows the run that stayed
/// on one thread bit for bit.
#[test]
fn a_run_moved_onto_two_threads_midway_keeps_every_bond_s_history() {
    let (steps, midway) = (3000, 1700);
    let (x1, w1, e1, ..) = run_on(1, steps);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let (mut solver, mut events) = one.install(|| {
        let mut solver = pulled_block();
        let mut events = Vec::new();
        for _ in 0..midway {
            solver.step().expect("stable step");
            events.extend(solver.take_events());
        }
        (solver, events)
    });
    let softened_midway = events.iter().filter(|e| e.state == BondState::Softening).count();
    assert!(softened_midway > 0, "some bonds should have softened by the move");
    two.install(|| {
        for _ in midway..steps {
            solver.step().expect("stable step");
            events.extend(solver.take_events());
        }
    });
    assert_eq!(events, e1, "bond events differ after the move");
    let (x2, w2) = (&solver.particles.position, &solver.particles.spin);
    let differ = x1.iter().zip(x2).filter(|(a, b)| a != b).count() + w1.iter().zip(w2).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} positions or spins differ after the move");
}

/// A step six times too long for the block blows up at the same step on any thread
/// count, and the disc named is the same: the lowest-numbered one that
/// moved too far, whichever thread drifted it.
#[test]
fn a_blow_up_names_the_same_step_and_disc_on_one_two_and_three_threads() {
    let blow_up = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut solver = pulled_block();
            solver.settings.timestep_s *= 6.0;
            (0..3000).find_map(|_| solver.step().err()).expect("a step 6 times too long should blow up")
        })
    };
    let one = blow_up(1);
    // Many steps in, with bonds stretched and contacts made: not a start that is wrong from the first step.
    assert!(matches!(one, native_dem::StepError::Unstable { step: 10.., .. }), "{one:?}");
    for threads in [2, 3] {
        assert_eq!(blow_up(threads), one, "on {threads} threads");
    }
}
