//! `gepdem reproduce`: checks everything it can before any long work (the
//! engine, the experiments, the output folder and its finished stages), then
//! runs the paper's calibration end to end and writes OUT/report.html.

use std::path::PathBuf;

use gepdem::engine::{self, EngineOptions};
use gepdem::reproduce::{self, plan, report, runner};

use crate::Failure;

#[derive(clap::Args)]
pub struct ReproduceArgs {
    /// Small campaigns, coarse packings and short joints: about two minutes on two cores.
    #[arg(long)]
    pub quick: bool,
    #[arg(long, default_value = "native")]
    pub engine: String,
    /// The user's own curves (docs/experiments.md) in place of the default targets.
    #[arg(long)]
    pub experiments: Option<PathBuf>,
    /// Commands run at once inside a stage (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: ReproduceArgs) -> Result<(), Failure> {
    let input = |e: anyhow::Error| Failure::Input(e);
    // An engine that is not built fails here, not twenty minutes in.
    engine::create(&args.engine, &EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None }).map_err(input)?;
    let (experiments, targets) = match &args.experiments {
        Some(dir) => {
            let loaded = gepdem::experiments::load(dir).map_err(|e| input(e.into()))?;
            let targets = reproduce::targets_from(&loaded).map_err(|e| input(anyhow::anyhow!(e)))?;
            let absolute = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.clone());
            (Some(absolute), targets)
        }
        None => (None, plan::UserTargets::default()),
    };
    let settings = plan::Settings { quick: args.quick, engine: args.engine.clone(), experiments };
    let stages = plan::stages(&settings, &targets);
    runner::prepare(&args.out, &settings, &stages).map_err(|e| input(e.into()))?;
    let exe =
        std::env::current_exe().map_err(|e| Failure::Run(anyhow::anyhow!("cannot find the gepdem binary: {e}")))?;
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let write_report = |out: &std::path::Path| report::write(out, &settings);
    let runner = runner::Runner { out: &args.out, exe: &exe, jobs, settings: &settings, report: &write_report };
    runner.run(&stages).map_err(Failure::Run)?;
    Ok(())
}
