//! Native-engine throughput on the Table 4 UT specimen (a benchmark that prints
//! figures, not a timed test):
//!   * particle-steps per second over a fixed window of steps, 1 thread and all threads,
//!     on the Table 4 UT and on one of four times its area (the thread-efficiency goal,
//!     read from five pairs of windows and their median, each pair's windows stepping in
//!     turns of 0.4 s or more so that both see the same host, and from the median step);
//!   * what the host allows: as many one-thread windows at once as there are cores, each
//!     against one alone (a VM's cores may share a physical core or its power budget);
//!   * wall time of one UT run to failure, packing included;
//!   * the default-resolution SLJ (AL–AL) to failure on one thread and on all cores, and
//!     its efficiency and what the host allows from five pairs of windows in turns.
//!
//!     cargo bench --bench ut_throughput
//!     cargo bench --features lammps,liggghts --bench ut_throughput   # all three engines, one scene

use std::time::Instant;

use gepdem::config;
use gepdem::engine::{native, EngineOptions};
use gepdem::timestep;
use gepdem::virtual_tests::{self, slj, ut};

const WINDOW_STEPS: u64 = 5000;
const GOAL_PER_CORE: f64 = 2.0e7;
const GOAL_RUN_S: f64 = 10.0;
#[cfg_attr(not(feature = "lammps"), allow(dead_code))]
const GOAL_OVER_LAMMPS: f64 = 3.0;
const GOAL_EFFICIENCY: f64 = 0.8;
/// The default SLJ's window: its steps are a quarter of the large UT's.
const SLJ_WINDOW_STEPS: u64 = 20_000;
/// Pairs of one-thread and all-thread windows the large UT's efficiency is read from (odd: one median).
const EFFICIENCY_PAIRS: usize = 5;

fn main() {
    let parameters = config::defaults();
    let t0 = Instant::now();
    let scene = ut::build_scene(&parameters, 1).expect("scene");
    let packing_s = t0.elapsed().as_secs_f64();
    let stepping = timestep::choose(&scene, &parameters.solver, parameters.ut.grip_speed_m_s);
    let protocol = ut::protocol(&parameters, &scene, &stepping, None);
    let n = scene.particles.len();
    println!("UT specimen (Table 4): {n} particles, {} bonds, packing {packing_s:.2} s", scene.bonds.len());
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    for threads in [1, cores] {
        let rate = window_rate(&scene, &protocol, threads);
        println!(
            "  {threads} thread(s): {rate:.3e} particle-steps/s ({:.3e} per core; goal {GOAL_PER_CORE:.0e} per core: {:.0}%)",
            rate / threads as f64,
            100.0 * rate / threads as f64 / GOAL_PER_CORE
        );
    }
    // The large specimen the thread goal is set on: four times the area.
    let mut large = parameters.clone();
    large.ut.length_mm *= 2.0;
    large.ut.width_mm *= 2.0;
    large.ut.gauge_length_mm *= 2.0;
    let large_scene = ut::build_scene(&large, 1).expect("large scene");
    let large_stepping = timestep::choose(&large_scene, &large.solver, large.ut.grip_speed_m_s);
    let large_protocol = ut::protocol(&large, &large_scene, &large_stepping, None);
    // One window is one draw of the host's load: on a shared VM the same
    // pair of windows, one after the other, read 49-81 % within an hour.
    // So each pair's one-thread and all-thread windows (and the host's
    // ceiling, one-thread windows on every core at once) step in turns of
    // TURN_S or more, each in its own solver from the same start, and every
    // pair is printed; their median is the figure.
    let mut efficiencies = Vec::new();
    let mut allowed = Vec::new();
    let (mut steps_one, mut steps_all) = (Vec::new(), Vec::new());
    for pair in 1..=EFFICIENCY_PAIRS {
        let turns = interleaved_windows(&large_scene, &large_protocol, cores, WINDOW_STEPS);
        let efficiency = turns.one_s / (cores as f64 * turns.all_s);
        let host = turns.one_s / turns.at_once_s;
        efficiencies.push(efficiency);
        allowed.push(host);
        let rate = |wall_s: f64| (large_scene.particles.len() as f64 * turns.steps as f64) / wall_s;
        println!(
            "  large UT ({} particles), pair {pair} of {EFFICIENCY_PAIRS}: 1 thread {:.3e}, {cores} threads {:.3e} \
             particle-steps/s: {cores}-thread efficiency {:.0}%; {cores} one-thread windows at once {:.3e} in all \
             ({:.0}% of {cores} alone)",
            large_scene.particles.len(),
            rate(turns.one_s),
            rate(turns.all_s),
            100.0 * efficiency,
            cores as f64 * rate(turns.at_once_s),
            100.0 * host
        );
        steps_one.extend(turns.step_one_s);
        steps_all.extend(turns.step_all_s);
    }
    let median = median_of(&mut efficiencies);
    println!(
        "  large UT {cores}-thread efficiency over {EFFICIENCY_PAIRS} pairs: median {:.0}% (range {:.0}-{:.0}%; goal ≥ {:.0}%: {})",
        100.0 * median,
        100.0 * efficiencies[0],
        100.0 * efficiencies[efficiencies.len() - 1],
        100.0 * GOAL_EFFICIENCY,
        if median >= GOAL_EFFICIENCY { "met" } else { "not met" }
    );
    // A step on several threads waits for the slowest, so every pause the
    // host inflicts on either core stalls them all: the windows' rates mix
    // the solver's scaling with the host's pauses. The typical step, the
    // median over all the pairs' steps, leaves the pauses out.
    let (one_s, all_s) = (median_of(&mut steps_one), median_of(&mut steps_all));
    println!(
        "  large UT, median step over the {EFFICIENCY_PAIRS} pairs: 1 thread {:.0} µs, {cores} threads {:.0} µs: \
         {cores}-thread efficiency of the typical step {:.0}%",
        1e6 * one_s,
        1e6 * all_s,
        100.0 * one_s / (cores as f64 * all_s)
    );
    // What the host lets the cores do at once bounds any solver's threads:
    // the solver's own loss is what its efficiency leaves of that.
    let host = median_of(&mut allowed);
    println!(
        "  large UT, what the host allows: {cores} one-thread windows at once run at a median {:.0}% of one alone; \
         the {cores}-thread efficiency's median is {:.0}% of that",
        100.0 * host,
        100.0 * median / host
    );
    slj_threads(cores);
    let (wall, steps) = ut_run("native", None, &parameters);
    println!(
        "  one UT run to failure (default threads: {}, as {n} particles is {} {} particles): {wall:.2} s, \
         {steps} steps, {:.3e} particle-steps/s overall (goal ≤ {GOAL_RUN_S} s: {})",
        if n < native::THREADS_PAY_FROM_PARTICLES { "one" } else { "all cores" },
        if n < native::THREADS_PAY_FROM_PARTICLES { "below" } else { "at least" },
        native::THREADS_PAY_FROM_PARTICLES,
        n as f64 * steps as f64 / wall,
        if wall <= GOAL_RUN_S { "met" } else { "not met" }
    );
    #[cfg(feature = "lammps")]
    {
        let (native_1, _) = ut_run("native", Some(1), &parameters);
        let (lammps, steps) = ut_run("lammps", None, &parameters);
        let (lammps_2, _) = ut_run_mpi(2, &parameters);
        println!(
            "  same UT run on LAMMPS (serial, gepdem styles): {lammps:.2} s, {:.3e} particle-steps/s; \
             native on 1 thread {native_1:.2} s: native/LAMMPS = {:.2}× (goal ≥ {GOAL_OVER_LAMMPS}×)",
            n as f64 * steps as f64 / lammps,
            lammps / native_1
        );
        println!(
            "  LAMMPS on 2 MPI ranks: {lammps_2:.2} s, {:.3e} particle-steps/s ({:.2}× its 1-rank speed)",
            n as f64 * steps as f64 / lammps_2,
            lammps / lammps_2
        );
    }
    // Every engine this build has, serially, on the same Table 4 UT run to failure.
    let mut rates = Vec::new();
    for engine in gepdem::engine::names() {
        let (wall, steps) = ut_run(engine, Some(1), &parameters);
        rates.push(format!("{engine} {:.3e} ({wall:.2} s)", n as f64 * steps as f64 / wall));
    }
    println!("  particle-steps/s on one core, same scene and run: {}", rates.join(", "));
}

/// The default-resolution SLJ (AL–AL): the whole run a user waits for
/// (packing and the shear run for its density scale included) to failure on
/// one thread and on all `cores`, one after the other; then the efficiency
/// and what the host allows from pairs of windows in turns, as on the large UT,
/// at the density scale the run chose.
fn slj_threads(cores: usize) {
    let parameters = config::defaults();
    let run = |threads: usize| {
        let options = EngineOptions { threads: Some(threads), workdir: None, mpi_ranks: None };
        let t = Instant::now();
        let outcome = virtual_tests::run_quietly("slj", "native", &options, &parameters, 1).expect("SLJ run");
        (t.elapsed().as_secs_f64(), outcome)
    };
    let (one, outcome) = run(1);
    let (all, _) = run(cores);
    println!(
        "  SLJ AL–AL to failure ({} particles, {} steps): 1 thread {one:.2} s, {cores} threads {all:.2} s: \
         {cores}-thread efficiency {:.0}% (one draw each)",
        outcome.particles,
        outcome.run.steps,
        100.0 * one / (cores as f64 * all)
    );
    let mut solver = parameters.solver.clone();
    solver.density_scale = config::AutoOr::Value(outcome.stepping.mass_scale);
    let mut scene = slj::build_scene(&parameters, 1).expect("SLJ scene");
    let loading = slj::loading(&parameters, &mut scene, &solver, true);
    let (mut efficiencies, mut allowed) = (Vec::new(), Vec::new());
    for _ in 0..EFFICIENCY_PAIRS {
        let turns = interleaved_windows(&scene, &loading.protocol, cores, SLJ_WINDOW_STEPS);
        efficiencies.push(turns.one_s / (cores as f64 * turns.all_s));
        allowed.push(turns.one_s / turns.at_once_s);
    }
    let shown = |v: &[f64]| v.iter().map(|e| format!("{:.0}", 100.0 * e)).collect::<Vec<_>>().join(", ");
    println!(
        "  SLJ AL–AL, {EFFICIENCY_PAIRS} pairs of windows in turns: {cores}-thread efficiency {} %; \
         {cores} one-thread windows at once {} % of one alone",
        shown(&efficiencies),
        shown(&allowed)
    );
    let (median, host) = (median_of(&mut efficiencies), median_of(&mut allowed));
    println!(
        "  SLJ AL–AL {cores}-thread efficiency: median {:.0}% (goal ≥ {:.0}%: {}); the host allows {:.0}%, \
         and the efficiency is {:.0}% of that",
        100.0 * median,
        100.0 * GOAL_EFFICIENCY,
        if median >= GOAL_EFFICIENCY { "met" } else { "not met" },
        100.0 * host,
        100.0 * median / host
    );
}

/// How long a one-thread turn of [`interleaved_windows`] lasts at least:
/// each turn restarts a solver's threads, which on a busy VM cost up to a
/// few milliseconds (measured on the default SLJ: turns of 250 steps,
/// about 30 ms on two threads, read a 2-thread step 40 % longer than
/// stepping straight on).
const TURN_S: f64 = 0.4;

/// The wall times of a window of `steps` on one thread, on `cores` threads,
/// and on `cores` one-thread solvers at once, taken in turns (of
/// [`TURN_S`] or more on one thread, the order rotating) so that all three
/// see the same host; and each step's wall time on one thread and on `cores`.
struct Turns {
    steps: u64,
    one_s: f64,
    all_s: f64,
    at_once_s: f64,
    step_one_s: Vec<f64>,
    step_all_s: Vec<f64>,
}

fn interleaved_windows(
    scene: &gepdem::scene::Scene,
    protocol: &gepdem::engine::Protocol,
    cores: usize,
    window_steps: u64,
) -> Turns {
    let pool = |threads: usize| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let (one_pool, all_pool) = (pool(1), pool(cores));
    let once_pools: Vec<rayon::ThreadPool> = (0..cores).map(|_| pool(1)).collect();
    const WARM_UP_STEPS: u64 = 500;
    let warmed = |pool: &rayon::ThreadPool| {
        pool.install(|| {
            let mut solver = native::build_solver(scene, protocol).expect("solver");
            let t = Instant::now();
            for _ in 0..WARM_UP_STEPS {
                solver.step().unwrap();
            }
            (solver, t.elapsed().as_secs_f64() / WARM_UP_STEPS as f64)
        })
    };
    let (mut one, one_step_s) = warmed(&one_pool);
    let turn_steps = ((TURN_S / one_step_s).ceil() as u64).clamp(250, window_steps / 2);
    let (mut all, _) = warmed(&all_pool);
    let mut once: Vec<_> = once_pools.iter().map(|p| warmed(p).0).collect();
    let blocks = window_steps / turn_steps;
    let mut turns = Turns {
        steps: blocks * turn_steps,
        one_s: 0.0,
        all_s: 0.0,
        at_once_s: 0.0,
        step_one_s: Vec::new(),
        step_all_s: Vec::new(),
    };
    let timed_steps = |pool: &rayon::ThreadPool, solver: &mut native_dem::Solver, steps: &mut Vec<f64>| {
        pool.install(|| {
            for _ in 0..turn_steps {
                let step = Instant::now();
                solver.step().unwrap();
                steps.push(step.elapsed().as_secs_f64());
            }
        })
    };
    for block in 0..blocks {
        for turn in 0..3 {
            let t = Instant::now();
            match (block as usize + turn) % 3 {
                0 => timed_steps(&one_pool, &mut one, &mut turns.step_one_s),
                1 => timed_steps(&all_pool, &mut all, &mut turns.step_all_s),
                _ => std::thread::scope(|scope| {
                    for (solver, pool) in once.iter_mut().zip(&once_pools) {
                        scope.spawn(move || timed_steps(pool, solver, &mut Vec::new()));
                    }
                }),
            }
            let wall = t.elapsed().as_secs_f64();
            match (block as usize + turn) % 3 {
                0 => turns.one_s += wall,
                1 => turns.all_s += wall,
                _ => turns.at_once_s += wall,
            }
        }
    }
    turns
}

/// Native particle-steps per second over a window of steps on `threads`
/// threads, after warming up past the first neighbour rebuilds.
fn window_rate(scene: &gepdem::scene::Scene, protocol: &gepdem::engine::Protocol, threads: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut solver = native::build_solver(scene, protocol).expect("solver");
        for _ in 0..500 {
            solver.step().unwrap();
        }
        let t = Instant::now();
        for _ in 0..WINDOW_STEPS {
            solver.step().unwrap();
        }
        (scene.particles.len() as f64 * WINDOW_STEPS as f64) / t.elapsed().as_secs_f64()
    })
}

fn median_of(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Wall time and steps of one UT run to failure on `engine_name`.
fn ut_run(engine_name: &str, threads: Option<usize>, parameters: &config::Parameters) -> (f64, u64) {
    ut_run_with(engine_name, EngineOptions { threads, workdir: None, mpi_ranks: None }, parameters)
}

#[cfg(feature = "lammps")]
fn ut_run_mpi(ranks: u32, parameters: &config::Parameters) -> (f64, u64) {
    ut_run_with("lammps", EngineOptions { threads: None, workdir: None, mpi_ranks: Some(ranks) }, parameters)
}

fn ut_run_with(engine_name: &str, options: EngineOptions, parameters: &config::Parameters) -> (f64, u64) {
    if cfg!(feature = "lammps") {
        // The LAMMPS worker is the gepdem binary next to this benchmark (target/release/gepdem).
        let bin = std::env::current_exe().unwrap().parent().unwrap().parent().unwrap().join("gepdem");
        std::env::set_var("GEPDEM_BIN", bin);
    }
    let t = Instant::now();
    let outcome = virtual_tests::run_quietly("ut", engine_name, &options, parameters, 1).expect("UT run");
    (t.elapsed().as_secs_f64(), outcome.run.steps)
}
