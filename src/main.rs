//! The `gepdem` command line: it parses the arguments and hands each
//! subcommand to its file in `commands/`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;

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
    Simulate(commands::simulate::SimulateArgs),
    /// Run a Latin-hypercube campaign of virtual experiments into DIR/dataset.csv (or `campaign merge`).
    Campaign(commands::campaign::CampaignCommand),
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
    Crosscheck(commands::crosscheck::CrosscheckArgs),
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => commands::simulate::run(args),
        Command::Crosscheck(args) => commands::crosscheck::run(args),
        Command::Campaign(c) => commands::campaign::run(c),
        Command::Regress(args) => commands::regress::run(args),
        Command::Sensitivity(args) => commands::sensitivity::run(args),
        Command::Calibrate(args) => commands::calibrate::run(args),
        Command::Study(s) => commands::study::run(s),
        Command::Reproduce(args) => commands::reproduce::run(args),
        #[cfg(feature = "lammps")]
        Command::LammpsRun { script } => gepdem::engine::lammps::run_script(&script).map_err(commands::Failure::Run),
        #[cfg(feature = "lammps")]
        Command::LammpsWorker { job } => gepdem::engine::lammps::run_worker(&job).map_err(commands::Failure::Run),
        Command::Experiments(c) => commands::experiments::run(c),
        Command::Effects { json } => commands::effects::list(json),
        Command::Twin(args) => commands::twin::run(args),
        Command::Diagnose(args) => commands::diagnose::run(args),
        Command::Params { params, set } => commands::params::run(params.as_deref(), &set),
    };
    commands::failure::exit_code(result)
}
