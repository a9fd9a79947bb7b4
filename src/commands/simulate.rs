//! `gepdem simulate`: one virtual experiment, written to result.json,
//! curve.csv and a plot (and VTK frames on request).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use gepdem::config;
use gepdem::engine::{self, EngineOptions};
use gepdem::output::{self, plot, vtk::FrameWriter};
use gepdem::virtual_tests::{self, Progress, TestContext, TestError, TestOutcome};

use crate::commands::Failure;

#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Virtual test to run.
    #[arg(long, default_value = "ut")]
    test: String,
    /// Simulation engine (native; lammps and liggghts need a feature build).
    #[arg(long, default_value = "native")]
    engine: String,
    /// Parameter file (TOML) overlaid on the built-in Teroson MS 9399 defaults.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Override one parameter, e.g. --set sb_emod_mpa=2.0 or --set solver.timestep_s=1e-6.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Write VTK frames for ParaView to OUT/vtk/.
    #[arg(long)]
    vtk: bool,
    /// Number of VTK frames spread up to the test's maximum strain (the final state is always written).
    #[arg(long, default_value_t = 50)]
    frames: u32,
    /// Packing seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads for the native engine (default: all cores from 2048 particles; one below, where the solver keeps its stages on one thread).
    #[arg(long)]
    threads: Option<usize>,
    /// MPI ranks for the LAMMPS engine: runs its worker under `mpirun -np N`.
    #[arg(long)]
    mpi: Option<u32>,
    /// Unmodelled effects to switch on, NAME=VALUE[,NAME=VALUE] (`gepdem effects` lists them).
    #[arg(long, default_value = "")]
    effects: String,
}

pub fn run(args: SimulateArgs) -> Result<(), Failure> {
    let loaded = config::load(args.params.as_deref(), &args.set).map_err(|e| Failure::Input(e.into()))?;
    let mut engine = engine::create(
        &args.engine,
        &EngineOptions { threads: args.threads, workdir: Some(args.out.join("engine")), mpi_ranks: args.mpi },
    )
    .map_err(Failure::Input)?;
    let test = virtual_tests::create(&args.test).map_err(Failure::Input)?;
    let effects = gepdem::effects::EffectSet::parse(&args.effects)
        .map_err(|e| Failure::Input(anyhow::anyhow!("--effects: {e}")))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))
        .map_err(Failure::Input)?;
    // Under `mpirun -np N gepdem simulate --engine lammps`, every rank runs the
    // test and only rank 0 writes.
    let writer = mpi_rank() == 0;
    for stale in ["result.json", "failure.json"].iter().filter(|_| writer) {
        let _ = std::fs::remove_file(args.out.join(stale));
    }
    let mut frames =
        if args.vtk && writer { Some(FrameWriter::new(&args.out.join("vtk")).map_err(Failure::Run)?) } else { None };
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {prefix} [{elapsed_precise}] {bar:30} {msg}").expect("valid template"),
    );
    bar.set_prefix(format!("{} on {}", args.test, args.engine));
    let on_progress = |p: Progress| {
        bar.set_position((p.fraction * 1000.0) as u64);
        bar.set_message(p.message);
    };
    let mut last_frame = None;
    let mut on_frame = |f: &gepdem::engine::Frame| -> anyhow::Result<()> {
        if let Some(w) = frames.as_mut() {
            w.write(f)?;
        }
        last_frame = Some(f.step);
        Ok(())
    };
    let started = Instant::now();
    let mut ctx = TestContext {
        parameters: &loaded.parameters,
        seed: args.seed,
        effects: &effects,
        frames: args.vtk.then_some(args.frames),
        on_frame: &mut on_frame,
        on_progress: &on_progress,
    };
    let outcome = test.run(engine.as_mut(), &mut ctx);
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            let message = match &e {
                TestError::Engine(engine::EngineError::Unstable { .. }) => {
                    let forced = loaded.parameters.solver.timestep_s.value();
                    let hint = match forced {
                        Some(dt) => format!(" (solver.timestep_s = {dt:e} s was forced; set it to \"auto\")"),
                        None => String::new(),
                    };
                    format!("{e}{hint}")
                }
                _ => e.to_string(),
            };
            let record = json!({ "status": "failed", "test": args.test, "engine": args.engine, "seed": args.seed, "reason": message });
            let _ = output::write_json(&args.out.join("failure.json"), &record);
            return Err(Failure::Run(anyhow::anyhow!(
                "{message}; no results written (see {})",
                args.out.join("failure.json").display()
            )));
        }
    };
    if writer {
        write_outcome(&args, &loaded.parameters, &outcome, wall).map_err(Failure::Run)?;
        print_summary(&args.out, &outcome, wall);
    }
    Ok(())
}

fn write_outcome(
    args: &SimulateArgs,
    parameters: &config::Parameters,
    o: &TestOutcome,
    wall: f64,
) -> anyhow::Result<()> {
    output::write_atomic(&args.out.join("curve.csv"), output::curve_csv(&o.curve).as_bytes())?;
    let series = o
        .plot
        .series
        .iter()
        .map(|s| plot::Series {
            label: s.label.clone(),
            points: o
                .curve
                .column(&s.x)
                .unwrap_or_default()
                .into_iter()
                .zip(o.curve.column(&s.y).unwrap_or_default())
                .collect(),
        })
        .collect();
    plot::line_plot_svg(
        &args.out.join(&o.plot.file),
        &plot::LinePlot { title: &o.plot.title, x_label: &o.plot.x_label, y_label: &o.plot.y_label, series },
    )?;
    let record = json!({
        "status": "ok",
        "gepdem_version": env!("CARGO_PKG_VERSION"),
        "git_revision": env!("GEPDEM_GIT_REV"),
        "test": o.test,
        "engine": args.engine,
        "mpi_ranks": mpi_world_size().max(args.mpi.unwrap_or(1)),
        "seed": args.seed,
        "effects": if args.effects.is_empty() { "none" } else { args.effects.as_str() },
        "parameters": parameters,
        "particles": o.particles,
        "bonds": o.bonds,
        "stepping": o.stepping,
        "quasi_static": o.quasi_static,
        "run": o.run,
        "properties": o.properties_json(),
        "timing": {
            "wall_time_s": wall,
            "threads": args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
            "by_stage": o.run.time_by_stage,
        },
    });
    // result.json last: its presence means the other files are complete.
    output::write_json(&args.out.join("result.json"), &record)
}

fn print_summary(out: &Path, o: &TestOutcome, wall: f64) {
    println!("{} finished in {wall:.1} s: {} particles, {} bonds, {} steps", o.test, o.particles, o.bonds, o.run.steps);
    if let Some(time) = &o.run.time_by_stage {
        println!("  {}", time.describe());
    }
    for (k, v) in &o.properties {
        match v {
            Some(v) => println!("  {k} = {v:.4}"),
            None => println!("  {k} = (not reached)"),
        }
    }
    println!(
        "  quasi-static: max kinetic/strain energy before the peak {:.2e}, density scale {:.1}",
        o.quasi_static.max_kinetic_to_strain_energy_pre_peak, o.quasi_static.mass_scale
    );
    println!("results in {}", out.display());
}

/// This process's rank when started by `mpirun` (Open MPI sets the variable), else 0.
fn mpi_rank() -> u32 {
    std::env::var("OMPI_COMM_WORLD_RANK").ok().and_then(|r| r.parse().ok()).unwrap_or(0)
}

/// How many ranks `mpirun` started this process with (1 when it did not).
fn mpi_world_size() -> u32 {
    std::env::var("OMPI_COMM_WORLD_SIZE").ok().and_then(|r| r.parse().ok()).unwrap_or(1)
}
