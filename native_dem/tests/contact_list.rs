//! The contact list. When it is rebuilt must not change the trajectory: it
//! holds every pair that can touch, sorted, and a pair out of touch adds
//! nothing. A block stretched as a whole keeps its list long after each of
//! its discs has moved half a skin, the plain Verlet-list rule.

mod common;

use native_dem::dim::{self, Vect};
use native_dem::laws::{BreakRule, SoftBondParams};
use native_dem::packing;
use native_dem::{ContactModel, Particles, Solver, SolverSettings};

const R: f64 = 1.0e-4;

/// A quickly softening bond, so that the pull breaks some within the run.
fn params() -> SoftBondParams {
    SoftBondParams { softening_factor: 2.0, ..common::table4(BreakRule::Gamma) }
}

/// A hexagonal block, every seventh neighbour pair left unbonded (contacts),
/// its end columns carried apart at `grip_speed` and its inside started on
/// the matching stretch field, so that it deforms as a whole.
fn stretched_block(skin_radii: f64, grip_speed: f64) -> Solver {
    let lattice = packing::hexagonal(8e-3, 3e-3, R);
    let mut p = Particles::default();
    for (k, &x) in lattice.position.iter().enumerate() {
        let radius = if k % 3 == 0 { 0.9 * R } else { R };
        p.push(x, radius, dim::particle_mass(1400.0, radius));
    }
    let (left, right) =
        p.position.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x.x), b.max(x.x)));
    let centre = 0.5 * (left + right);
    let rate = 2.0 * grip_speed / (right - left);
    for i in 0..p.len() {
        let x = p.position[i].x;
        if x < left + R || x > right - R {
            p.prescribed[i] = true;
            p.velocity[i] = Vect::new(grip_speed * (x - centre).signum(), 0.0);
        } else {
            p.velocity[i] = Vect::new(rate * (x - centre), 0.0);
        }
    }
    let bonds = common::bond_most_neighbours(&p, &params(), 2.01 * R);
    let settings = SolverSettings {
        timestep_s: 2.0e-7,
        local_damping: 0.7,
        skin_m: skin_radii * R,
        contact: ContactModel { bond: params(), friction: 0.5 },
        max_step_fraction_of_radius: 1.0,
        energy_check_every: 100,
    };
    Solver::new(p, bonds, settings)
}

struct Run {
    position: Vec<Vect>,
    spin: Vec<f64>,
    broken: usize,
    rebuilds: u64,
    grip_travel_m: f64,
}

fn run(mut solver: Solver, steps: usize) -> Run {
    let start = solver.particles.position.clone();
    let mut broken = 0;
    for _ in 0..steps {
        solver.step().expect("stable step");
        broken += solver.take_events().iter().filter(|e| e.state.is_broken()).count();
    }
    let p = &solver.particles;
    let grip_travel_m =
        (0..p.len()).filter(|&i| p.prescribed[i]).map(|i| (p.position[i] - start[i]).norm()).fold(0.0, f64::max);
    Run {
        position: p.position.clone(),
        spin: p.spin.clone(),
        broken,
        rebuilds: solver.neighbour_rebuilds(),
        grip_travel_m,
    }
}

#[test]
fn a_tearing_block_follows_the_same_trajectory_whatever_its_lists_skin() {
    // Fast grips: the block tears within the run, and its halves spring back.
    let (narrow, wide) = (run(stretched_block(0.6, 6.0), 8000), run(stretched_block(2.0, 6.0), 8000));
    assert!(narrow.broken > 0, "the pull should break bonds");
    assert_ne!(narrow.rebuilds, wide.rebuilds, "the skins should rebuild the lists at different steps");
    let differ = narrow.position.iter().zip(&wide.position).filter(|(a, b)| a != b).count()
        + narrow.spin.iter().zip(&wide.spin).filter(|(a, b)| a != b).count();
    println!(
        "{} bonds broke; rebuilds {} (skin 0.6 r) and {} (2 r); {differ} positions or spins differ",
        narrow.broken, narrow.rebuilds, wide.rebuilds
    );
    assert_eq!(differ, 0, "{differ} positions or spins differ between the two skins");
}

#[test]
fn a_block_stretched_as_a_whole_keeps_its_list_long_after_its_grips_moved_half_a_skin() {
    let skin = 0.6 * R;
    let block = run(stretched_block(0.6, 0.3), 12000);
    let half_skins = block.grip_travel_m / (0.5 * skin);
    println!("grips moved {half_skins:.1} half-skins; {} rebuilds (the first at the start)", block.rebuilds);
    assert!(half_skins > 20.0, "the grips moved only {half_skins:.1} half-skins: the test proves nothing");
    assert_eq!(block.broken, 0, "no bond should break in this stretch");
    assert!(block.rebuilds <= 3, "{} rebuilds for a homogeneous stretch", block.rebuilds);
}
