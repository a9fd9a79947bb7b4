//! The `gepdem` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

mod commands;

use gepdem::config;
use gepdem::engine::{self, EngineOptions};
use gepdem::output::{self, plot, vtk::FrameWriter};
use gepdem::virtual_tests::{self, Progress, TestContext, TestError, TestOutcome};

#[derive(Parser)]
#[command(
    name = "gepdem",
    version,
    about = "Calibrates discrete element models of ductile adhesive joints with gene expression programming"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one virtual experiment and write result.json, curve.csv, a plot and optionally VTK.
    Simulate(SimulateArgs),
    /// Run a Latin-hypercube campaign of virtual experiments into DIR/dataset.csv (or `campaign merge`).
    Campaign(CampaignCommand),
    /// Fit a GEP symbolic model of one column of a data set; writes DIR/model.json, exports, Pareto front, parity plots.
    Regress(commands::regress::RegressArgs),
    /// One-at-a-time sweeps and Sobol indices of the SR models in a directory.
    Sensitivity(commands::sensitivity::SensitivityArgs),
    /// Find parameters whose SR predictions hit target properties; --verify runs the DE model on them.
    Calibrate(commands::calibrate::CalibrateArgs),
    /// The paper's calibration end to end (campaigns, GEP, calibration, validation, thickness, diagnosis) and OUT/report.html.
    Reproduce(commands::reproduce::ReproduceArgs),
    /// Parameter studies of the paper's §4.4 (`study thickness`).
    #[command(subcommand)]
    Study(commands::study::Study),
    /// Run one virtual experiment on several engines and compare their properties.
    Crosscheck(CrosscheckArgs),
    /// Check an experiments folder (manifest.toml and its curves), or reduce its lab curves (`experiments reduce`).
    Experiments(commands::experiments::ExperimentsCommand),
    /// Make synthetic experiments with withheld effects (manifest, CSVs, model.toml; truth.json apart).
    Twin(commands::twin::TwinArgs),
    /// Find where a calibrated model misses the experiments, which unmodelled effect explains it, and how far it closes the gap.
    Diagnose(commands::diagnose::DiagnoseArgs),
    /// List the unmodelled effects the gap diagnosis can switch on, with their parameters.
    Effects {
        /// Print a JSON list of {"name", "parameters": [{"name", "unit", "min", "max"}]}.
        #[arg(long)]
        json: bool,
    },
    /// Print the parameters that a file and overrides resolve to, as TOML.
    Params {
        #[arg(long)]
        params: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Rerun a LAMMPS input that gepdem saved, with gepdem's LAMMPS styles loaded.
    #[cfg(feature = "lammps")]
    LammpsRun { script: PathBuf },
    /// Internal: the LAMMPS worker process started by `--engine lammps`.
    #[cfg(feature = "lammps")]
    #[command(hide = true)]
    LammpsWorker { job: PathBuf },
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
struct CampaignCommand {
    #[command(subcommand)]
    action: Option<CampaignAction>,
    #[command(flatten)]
    run: CampaignArgs,
}

#[derive(Subcommand)]
enum CampaignAction {
    /// Join the shard directories of one campaign into DIR.
    Merge {
        #[arg(long)]
        out: PathBuf,
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
}

#[derive(clap::Args)]
struct CampaignArgs {
    /// Built-in design (bulk, interlaminar) or a design in --design-file.
    #[arg(long, default_value = "bulk")]
    design: String,
    /// TOML file of designs, in the format of data/designs.toml.
    #[arg(long)]
    design_file: Option<PathBuf>,
    /// Number of Latin-hypercube samples in the whole campaign.
    #[arg(long)]
    samples: Option<usize>,
    #[arg(long, default_value = "native")]
    engine: String,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the campaign already in --out.
    #[arg(long)]
    resume: bool,
    /// Run only slice I of N (1-based), e.g. for a cluster job array.
    #[arg(long, default_value = "1/1")]
    shard: String,
    /// Base parameter file every sample starts from.
    #[arg(long)]
    params: Option<PathBuf>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Samples run at once (default: one per core).
    #[arg(long)]
    workers: Option<usize>,
}

#[derive(clap::Args)]
struct CrosscheckArgs {
    #[arg(long, default_value = "ut")]
    test: String,
    /// Comma-separated engines; the first is the reference.
    #[arg(long, default_value = "native,lammps")]
    engines: String,
    #[arg(long)]
    params: Option<PathBuf>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Relative tolerance for one property, e.g. --tolerance peak_strain=0.1.
    #[arg(long = "tolerance", value_name = "PROPERTY=REL")]
    tolerance: Vec<String>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct SimulateArgs {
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
    /// Worker threads for the native engine (default: one below 16 000 particles, where a second one slows a run down; all cores above).
    #[arg(long)]
    threads: Option<usize>,
    /// MPI ranks for the LAMMPS engine: runs its worker under `mpirun -np N`.
    #[arg(long)]
    mpi: Option<u32>,
    /// Unmodelled effects to switch on, NAME=VALUE[,NAME=VALUE] (`gepdem effects` lists them).
    #[arg(long, default_value = "")]
    effects: String,
}

/// Exit status 2: the input was wrong; 1: the run itself failed.
pub(crate) enum Failure {
    Input(anyhow::Error),
    Run(anyhow::Error),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate(args),
        Command::Crosscheck(args) => crosscheck(args),
        Command::Campaign(c) => campaign(c),
        Command::Regress(args) => commands::regress::run(args),
        Command::Sensitivity(args) => commands::sensitivity::run(args),
        Command::Calibrate(args) => commands::calibrate::run(args),
        Command::Study(s) => commands::study::run(s),
        Command::Reproduce(args) => commands::reproduce::run(args),
        #[cfg(feature = "lammps")]
        Command::LammpsRun { script } => gepdem::engine::lammps::run_script(&script).map_err(Failure::Run),
        #[cfg(feature = "lammps")]
        Command::LammpsWorker { job } => gepdem::engine::lammps::run_worker(&job).map_err(Failure::Run),
        Command::Experiments(c) => commands::experiments::run(c),
        Command::Effects { json } => commands::effects::list(json),
        Command::Twin(args) => commands::twin::run(args),
        Command::Diagnose(args) => commands::diagnose::run(args),
        Command::Params { params, set } => {
            config::load(params.as_deref(), &set).map_err(|e| Failure::Input(e.into())).and_then(|l| {
                print!("{}", toml::to_string(&l.parameters).map_err(|e| Failure::Run(e.into()))?);
                Ok(())
            })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
        Err(Failure::Run(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn simulate(args: SimulateArgs) -> Result<(), Failure> {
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
        "timing": { "wall_time_s": wall, "threads": args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())) },
    });
    // result.json last: its presence means the other files are complete.
    output::write_json(&args.out.join("result.json"), &record)
}

fn print_summary(out: &Path, o: &TestOutcome, wall: f64) {
    println!("{} finished in {wall:.1} s: {} particles, {} bonds, {} steps", o.test, o.particles, o.bonds, o.run.steps);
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

fn crosscheck(args: CrosscheckArgs) -> Result<(), Failure> {
    let loaded = config::load(args.params.as_deref(), &args.set).map_err(|e| Failure::Input(e.into()))?;
    let test = virtual_tests::create(&args.test).map_err(Failure::Input)?;
    let mut tolerances = gepdem::crosscheck::tolerances_for(test.property_names());
    for t in &args.tolerance {
        let parsed =
            t.split_once('=').and_then(|(k, v)| v.trim().parse::<f64>().ok().map(|v| (k.trim().to_string(), v)));
        match parsed {
            Some((k, v)) if tolerances.contains_key(&k) && v >= 0.0 => {
                tolerances.insert(k, v);
            }
            _ => {
                let known: Vec<&String> = tolerances.keys().collect();
                return Err(Failure::Input(anyhow::anyhow!(
                    "bad --tolerance `{t}`: expected PROPERTY=REL with REL ≥ 0 and PROPERTY one of {known:?}"
                )));
            }
        }
    }
    let engines: Vec<&str> = args.engines.split(',').map(str::trim).filter(|e| !e.is_empty()).collect();
    if engines.len() < 2 {
        return Err(Failure::Input(anyhow::anyhow!("--engines needs at least two engines, e.g. native,lammps")));
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))
        .map_err(Failure::Input)?;
    let mut outcomes = Vec::new();
    for name in &engines {
        let options = EngineOptions { threads: None, workdir: Some(args.out.join(name)), mpi_ranks: None };
        eprintln!("running {} on {name} …", args.test);
        let outcome = virtual_tests::run_quietly(&args.test, name, &options, &loaded.parameters, args.seed)
            .map_err(|e| Failure::Run(anyhow::anyhow!("{name}: {e:#}")))?;
        outcomes.push(outcome);
    }
    let mut differences = Vec::new();
    for (name, outcome) in engines.iter().zip(&outcomes).skip(1) {
        differences.extend(gepdem::crosscheck::compare(&outcomes[0], name, outcome, &tolerances));
    }
    let spec = &outcomes[0].plot;
    let series = engines
        .iter()
        .zip(&outcomes)
        .map(|(name, o)| plot::Series {
            label: name.to_string(),
            points: o
                .curve
                .column(&spec.series[0].x)
                .unwrap_or_default()
                .into_iter()
                .zip(o.curve.column(&spec.series[0].y).unwrap_or_default())
                .collect(),
        })
        .collect();
    let title = format!("{}: {}", spec.title, engines.join(" vs "));
    plot::line_plot_svg(
        &args.out.join("crosscheck.svg"),
        &plot::LinePlot { title: &title, x_label: &spec.x_label, y_label: &spec.y_label, series },
    )
    .map_err(Failure::Run)?;
    let all_within = differences.iter().all(|d| d.within);
    let record = json!({
        "test": args.test,
        "engines": engines,
        "reference": engines[0],
        "seed": args.seed,
        "parameters": loaded.parameters,
        "differences": differences,
        "all_within_tolerance": all_within,
    });
    output::write_json(&args.out.join("crosscheck.json"), &record).map_err(Failure::Run)?;
    println!(
        "{:<26} {:>10} {:>14} {:>14} {:>10} {:>9}",
        "property", "engine", engines[0], "value", "rel diff", "tolerance"
    );
    for d in &differences {
        let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.6}"));
        println!(
            "{:<26} {:>10} {:>14} {:>14} {:>10} {:>9} {}",
            d.property,
            d.engine,
            fmt(d.reference),
            fmt(d.value),
            d.relative.map_or("-".to_string(), |r| format!("{:+.3}%", 100.0 * r)),
            format!("{:.1}%", 100.0 * d.tolerance),
            if d.within { "ok" } else { "EXCEEDED" }
        );
    }
    if all_within {
        Ok(())
    } else {
        Err(Failure::Run(anyhow::anyhow!(
            "engines differ beyond tolerance (see {})",
            args.out.join("crosscheck.json").display()
        )))
    }
}

/// This process's rank when started by `mpirun` (Open MPI sets the variable), else 0.
fn mpi_rank() -> u32 {
    std::env::var("OMPI_COMM_WORLD_RANK").ok().and_then(|r| r.parse().ok()).unwrap_or(0)
}

/// How many ranks `mpirun` started this process with (1 when it did not).
fn mpi_world_size() -> u32 {
    std::env::var("OMPI_COMM_WORLD_SIZE").ok().and_then(|r| r.parse().ok()).unwrap_or(1)
}

fn campaign(command: CampaignCommand) -> Result<(), Failure> {
    use gepdem::campaign::{self, run};
    if let Some(CampaignAction::Merge { out, shards }) = command.action {
        let n = run::merge(&shards, &out).map_err(Failure::Input)?;
        println!("merged {} shards: {n} samples in {}", shards.len(), out.join(run::DATASET).display());
        return Ok(());
    }
    let args = command.run;
    let input = |m: String| Failure::Input(anyhow::anyhow!(m));
    let samples = args.samples.ok_or_else(|| input("campaign: --samples N is required".into()))?;
    let out = args.out.ok_or_else(|| input("campaign: --out DIR is required".into()))?;
    if samples == 0 {
        return Err(input("campaign: --samples must be at least 1".into()));
    }
    let shard: campaign::Shard = args.shard.parse().map_err(|e: String| input(e))?;
    let design_text = match &args.design_file {
        Some(path) => Some(
            std::fs::read_to_string(path)
                .with_context(|| format!("cannot read design file {}", path.display()))
                .map_err(Failure::Input)?,
        ),
        None => None,
    };
    let file = args.design_file.as_ref().map(|p| p.to_string_lossy().into_owned());
    let design = campaign::design(&args.design, file.as_deref().zip(design_text.as_deref()))
        .map_err(|e| Failure::Input(e.into()))?;
    // The base parameters and every sample's keys must be valid before anything runs.
    config::load(args.params.as_deref(), &args.set).map_err(|e| Failure::Input(e.into()))?;
    let probe = campaign::samples(&design, 1, args.seed);
    config::load(args.params.as_deref(), &[args.set.clone(), probe[0].overrides()].concat())
        .map_err(|e| Failure::Input(anyhow::anyhow!("design `{}`: {e}", args.design)))?;
    let test = virtual_tests::create(&design.test).map_err(|e| {
        Failure::Input(e.context(format!("design `{}` runs the virtual test `{}`", args.design, design.test)))
    })?;
    engine::create(&args.engine, &EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None })
        .map_err(Failure::Input)?;
    let manifest = run::Manifest {
        design_name: args.design.clone(),
        design,
        samples,
        seed: args.seed,
        shard,
        engine: args.engine.clone(),
        params_file: args.params.clone(),
        set: args.set.clone(),
        properties: test.property_names().iter().map(|p| p.to_string()).collect(),
    };
    let workers = args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} campaign [{elapsed_precise}] {bar:30} {pos}/{len} {msg} ETA {eta}")
            .expect("valid template"),
    );
    let on_progress = |p: run::Progress| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        bar.set_message(format!("({} failed)", p.failed));
    };
    let started = Instant::now();
    let summary = run::run(&manifest, &out, args.resume, workers, &on_progress).map_err(Failure::Run)?;
    bar.finish_and_clear();
    println!(
        "campaign `{}` shard {}/{}: ran {} samples ({} failed), {} already done, in {:.1} s; data set {}",
        args.design,
        shard.index,
        shard.count,
        summary.ran,
        summary.failed,
        summary.already_done,
        started.elapsed().as_secs_f64(),
        out.join(run::DATASET).display()
    );
    Ok(())
}
