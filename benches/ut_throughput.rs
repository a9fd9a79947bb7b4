//! Native-engine throughput on the Table 4 UT specimen (a benchmark that prints
//! figures, not a timed test):
//!   * particle-steps per second over a fixed window of steps, 1 thread and all threads,
//!     on the Table 4 UT and on one of four times its area (the thread-efficiency goal,
//!     read from five pairs of windows in turn and their median, and from the median step);
//!   * what the host allows: as many one-thread windows at once as there are cores, each
//!     against one alone (a VM's cores may share a physical core or its power budget);
//!   * wall time of one UT run to failure, packing included;
//!   * the default-resolution SLJ (AL–AL) to failure on one thread and on all cores, and
//!     its efficiency and what the host allows from five pairs of windows.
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
/// The default SLJ's window: a step of it costs about a quarter of the large UT's.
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
    // One pair of windows is one draw of the host's load: on a shared VM the
    // same pair read 49-81 % within an hour. Pairs taken in turn, each
    // printed, and their median say more than any one. Each pair also has
    // one-thread windows on every core at once: what the host allows.
    let mut efficiencies = Vec::new();
    let mut allowed = Vec::new();
    let (mut steps_one, mut steps_all) = (Vec::new(), Vec::new());
    for pair in 1..=EFFICIENCY_PAIRS {
        let windows = three_windows(&large_scene, &large_protocol, cores, WINDOW_STEPS);
        let efficiency = windows.one_s / (cores as f64 * windows.all_s);
        let host = windows.one_s / windows.at_once_s;
        efficiencies.push(efficiency);
        allowed.push(host);
        let rate = |wall_s: f64| (large_scene.particles.len() as f64 * WINDOW_STEPS as f64) / wall_s;
        println!(
            "  large UT ({} particles), pair {pair} of {EFFICIENCY_PAIRS}: 1 thread {:.3e}, {cores} threads {:.3e} \
             particle-steps/s: {cores}-thread efficiency {:.0}%; {cores} one-thread windows at once {:.3e} in all \
             ({:.0}% of {cores} alone); {}",
            large_scene.particles.len(),
            rate(windows.one_s),
            rate(windows.all_s),
            100.0 * efficiency,
            cores as f64 * rate(windows.at_once_s),
            100.0 * host,
            split_shown(&windows.split)
        );
        steps_one.extend(windows.step_one_s);
        steps_all.extend(windows.step_all_s);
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
/// and what the host allows from pairs of windows, as on the large UT,
/// at the density scale the run chose.
fn slj_threads(cores: usize) {
    let parameters = config::defaults();
    let run = |threads: usize| {
        timed_run(
            "slj",
            "native",
            &EngineOptions { threads: Some(threads), workdir: None, mpi_ranks: None },
            &parameters,
        )
    };
    let (one, outcome) = run(1);
    let (all, outcome_all) = run(cores);
    println!(
        "  SLJ AL–AL to failure ({} particles, {} steps): 1 thread {one:.2} s, {cores} threads {all:.2} s: \
         {cores}-thread efficiency {:.0}% (one draw each)",
        outcome.particles,
        outcome.run.steps,
        100.0 * one / (cores as f64 * all)
    );
    // Which stage a thread count's loss is in, and whether the host left
    // the helpers' items to the calling thread.
    for (threads, o) in [(1, &outcome), (cores, &outcome_all)] {
        if let Some(time) = &o.run.time_by_stage {
            println!("    {threads} thread(s): {}", time.describe());
        }
    }
    let mut solver = parameters.solver.clone();
    solver.density_scale = config::AutoOr::Value(outcome.stepping.mass_scale);
    let mut scene = slj::build_scene(&parameters, 1).expect("SLJ scene");
    let loading = slj::loading(&parameters, &mut scene, &solver);
    let (mut efficiencies, mut allowed, mut splits) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..EFFICIENCY_PAIRS {
        let windows = three_windows(&scene, &loading.protocol, cores, SLJ_WINDOW_STEPS);
        efficiencies.push(windows.one_s / (cores as f64 * windows.all_s));
        allowed.push(windows.one_s / windows.at_once_s);
        splits.push(windows.split[0]);
    }
    let shown = |v: &[f64]| v.iter().map(|e| format!("{:.0}", 100.0 * e)).collect::<Vec<_>>().join(", ");
    println!(
        "  SLJ AL–AL, {EFFICIENCY_PAIRS} pairs of windows: {cores}-thread efficiency {} %; \
         {cores} one-thread windows at once {} % of one alone; the calling thread's part of the discs \
         at each window's end {} %",
        shown(&efficiencies),
        shown(&allowed),
        shown(&splits)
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

/// The wall times of a window of `steps` on one thread, on `cores` threads,
/// and on `cores` one-thread solvers at once (what the host allows any
/// solver), one after the other, each in its own solver from the same
/// start; and each step's wall time on one thread and on `cores`.
///
/// Not in turns: stepping the three in turns of 0.4 s or more, so that all
/// see the same host, read the default SLJ's 2-thread step 15-40 % slower
/// than stepping straight on (141 against 124 µs in turns of 2500 steps),
/// as a core left idle for a turn comes back slow on a busy VM: a bias
/// against the threads that a run of one solver never meets.
struct Windows {
    one_s: f64,
    all_s: f64,
    at_once_s: f64,
    step_one_s: Vec<f64>,
    step_all_s: Vec<f64>,
    /// Each thread's part of the discs at the end of the `cores`-thread
    /// window, as the solver moved it after the threads' times.
    split: Vec<f64>,
}

/// The threads' parts of the discs, for a person.
fn split_shown(split: &[f64]) -> String {
    let parts: Vec<String> = split.iter().map(|f| format!("{:.0}", 100.0 * f)).collect();
    format!("threads' parts of the discs {} %", parts.join("/"))
}

fn three_windows(
    scene: &gepdem::scene::Scene,
    protocol: &gepdem::engine::Protocol,
    cores: usize,
    steps: u64,
) -> Windows {
    let warmed = |pool: &rayon::ThreadPool| warmed_solver(pool, scene, protocol);
    let timed_window = |pool: &rayon::ThreadPool, solver: &mut native_dem::Solver, step_s: &mut Vec<f64>| {
        timed_steps(pool, solver, steps, step_s)
    };
    let pool = |threads: usize| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let (mut step_one_s, mut step_all_s) = (Vec::new(), Vec::new());
    let one_pool = pool(1);
    let one_s = timed_window(&one_pool, &mut warmed(&one_pool), &mut step_one_s);
    let all_pool = pool(cores);
    let mut all = warmed(&all_pool);
    let all_s = timed_window(&all_pool, &mut all, &mut step_all_s);
    let split = all.thread_split().to_vec();
    let once_pools: Vec<rayon::ThreadPool> = (0..cores).map(|_| pool(1)).collect();
    let mut once: Vec<_> = once_pools.iter().map(warmed).collect();
    let t = Instant::now();
    std::thread::scope(|scope| {
        for (solver, pool) in once.iter_mut().zip(&once_pools) {
            scope.spawn(move || timed_window(pool, solver, &mut Vec::new()));
        }
    });
    let at_once_s = t.elapsed().as_secs_f64();
    Windows { one_s, all_s, at_once_s, step_one_s, step_all_s, split }
}

/// Native particle-steps per second over a window of steps on `threads`
/// threads, after warming up past the first neighbour rebuilds.
fn window_rate(scene: &gepdem::scene::Scene, protocol: &gepdem::engine::Protocol, threads: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let wall_s = timed_steps(&pool, &mut warmed_solver(&pool, scene, protocol), WINDOW_STEPS, &mut Vec::new());
    (scene.particles.len() as f64 * WINDOW_STEPS as f64) / wall_s
}

/// A solver for `scene` built on `pool` and stepped past its first neighbour rebuilds.
fn warmed_solver(
    pool: &rayon::ThreadPool,
    scene: &gepdem::scene::Scene,
    protocol: &gepdem::engine::Protocol,
) -> native_dem::Solver {
    pool.install(|| {
        let mut solver = native::build_solver(scene, protocol).expect("solver");
        for _ in 0..500 {
            solver.step().unwrap();
        }
        solver
    })
}

/// The wall time of `steps` steps on `pool`, each step's own added to `step_s`.
fn timed_steps(pool: &rayon::ThreadPool, solver: &mut native_dem::Solver, steps: u64, step_s: &mut Vec<f64>) -> f64 {
    pool.install(|| {
        let t = Instant::now();
        for _ in 0..steps {
            let step = Instant::now();
            solver.step().unwrap();
            step_s.push(step.elapsed().as_secs_f64());
        }
        t.elapsed().as_secs_f64()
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
    let (wall, outcome) = timed_run("ut", engine_name, &options, parameters);
    (wall, outcome.run.steps)
}

/// Wall time and outcome of one run of `test` to its end on `engine_name`, seed 1.
fn timed_run(
    test: &str,
    engine_name: &str,
    options: &EngineOptions,
    parameters: &config::Parameters,
) -> (f64, virtual_tests::TestOutcome) {
    if cfg!(feature = "lammps") {
        // The LAMMPS worker is the gepdem binary next to this benchmark (target/release/gepdem).
        let bin = std::env::current_exe().unwrap().parent().unwrap().parent().unwrap().join("gepdem");
        std::env::set_var("GEPDEM_BIN", bin);
    }
    let t = Instant::now();
    let outcome = virtual_tests::run_quietly(test, engine_name, options, parameters, 1)
        .unwrap_or_else(|e| panic!("{test} run on {engine_name}: {e:#}"));
    (t.elapsed().as_secs_f64(), outcome)
}
