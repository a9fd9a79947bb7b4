//! `gepdem campaign`: a Latin-hypercube campaign of virtual experiments into
//! DIR/dataset.csv, resumable and sharded, and `campaign merge` of its shards.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Subcommand;
use indicatif::{ProgressBar, ProgressStyle};

use gepdem::config;
use gepdem::engine::{self, EngineOptions};
use gepdem::virtual_tests;

use crate::commands::Failure;

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct CampaignCommand {
    #[command(subcommand)]
    action: Option<CampaignAction>,
    #[command(flatten)]
    run: CampaignArgs,
}

#[derive(Subcommand)]
pub enum CampaignAction {
    /// Join the shard directories of one campaign into DIR.
    Merge {
        #[arg(long)]
        out: PathBuf,
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
}

#[derive(clap::Args)]
pub struct CampaignArgs {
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

pub fn run(command: CampaignCommand) -> Result<(), Failure> {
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
