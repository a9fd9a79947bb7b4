//! `gepdem reproduce`: checks everything it can before any long work (the
//! engine, the experiments, the output folder and its finished stages), then
//! runs the paper's calibration end to end and writes OUT/report.html.

use std::path::PathBuf;

use gepdem::engine::{self, EngineOptions};
use gepdem::reproduce::{self, plan, report, runner};

use crate::commands::Failure;

#[derive(clap::Args)]
pub struct ReproduceArgs {
    /// Small campaigns, coarse packings and short joints: about a minute on two cores.
    #[arg(long)]
    pub quick: bool,
    #[arg(long, default_value = "native")]
    pub engine: String,
    /// The user's own curves (docs/experiments.md) in place of the default targets.
    #[arg(long)]
    pub experiments: Option<PathBuf>,
    /// The base model (a parameter file over the Teroson defaults): the
    /// adhesive's density, the adherends, the bond-line thickness and the
    /// specimens' geometry. Every run that is not a calibrated one starts from it.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Campaign boxes in the shape of data/designs.toml: its [bulk] and
    /// [interlaminar] replace the built-in ones. Without one, and with
    /// --experiments, the boxes are derived from the lab's UT properties.
    #[arg(long)]
    pub design_file: Option<PathBuf>,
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
    let absolute = |p: &PathBuf| std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
    if let Some(p) = &args.params {
        gepdem::config::load(Some(p), &[]).map_err(|e| input(anyhow::anyhow!("--params: {e}")))?;
    }
    let mut targets = targets;
    if let Some(dir) = &args.experiments {
        let loaded = gepdem::experiments::load(dir).map_err(|e| input(e.into()))?;
        let base = gepdem::config::load(args.params.as_deref(), &[]).map_err(|e| input(e.into()))?.parameters;
        targets.calibration_strain_rate_per_s =
            reproduce::calibration_strain_rate(&loaded, &base).map_err(|e| input(anyhow::anyhow!(e)))?;
    }
    if let Some(file) = &args.design_file {
        let text = std::fs::read_to_string(file)
            .map_err(|e| input(anyhow::anyhow!("--design-file {}: cannot read: {e}", file.display())))?;
        for name in ["bulk", "interlaminar"] {
            match gepdem::campaign::design(name, Some((&file.display().to_string(), &text))) {
                Ok(_) => targets.designs_in_file.push(name.to_string()),
                Err(gepdem::campaign::DesignError::Unknown(..)) => {}
                Err(e) => return Err(input(anyhow::anyhow!("--design-file: {e}"))),
            }
        }
        if targets.designs_in_file.is_empty() {
            return Err(input(anyhow::anyhow!(
                "--design-file {}: has neither a [bulk] nor an [interlaminar] design (data/designs.toml shows the shape)",
                file.display()
            )));
        }
    }
    let settings = plan::Settings {
        quick: args.quick,
        engine: args.engine.clone(),
        experiments,
        params: args.params.as_ref().map(absolute),
        design_file: args.design_file.as_ref().map(absolute),
    };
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
