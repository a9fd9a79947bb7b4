//! `gepdem regress`: a GEP symbolic model of one column of a data set.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use gepdem::dataset;
use gepdem::gep::{self, symbols::Function, FitProgress, Settings};
use gepdem::models::{self, SavedModel};
use gepdem::output::{self, plot};

use crate::commands::Failure;

#[derive(clap::Args)]
pub struct RegressArgs {
    /// CSV with a header row, e.g. a campaign's dataset.csv.
    #[arg(long)]
    pub data: PathBuf,
    /// Column to model.
    #[arg(long)]
    pub target: String,
    /// Comma-separated input columns (default: a campaign's sampled parameters, else every other column).
    #[arg(long, value_delimiter = ',')]
    pub inputs: Option<Vec<String>>,
    /// Settings preset: thorough (the default: it fits best) or paper (Table 3's configuration).
    #[arg(long, default_value = "thorough")]
    pub preset: String,
    /// Wall-time budget in seconds (without it, runs stop on generations and are deterministic).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Separate validation CSV; without it a seeded random share of the rows is kept back for validation.
    #[arg(long)]
    pub validation: Option<PathBuf>,
    /// Share of the rows for training. Of the rest, half choose the model off
    /// the Pareto front (selection) and half score it (validation); with
    /// --validation FILE all of the rest choose it.
    #[arg(long, default_value_t = 2.0 / 3.0)]
    pub train_fraction: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Override the preset: independent runs.
    #[arg(long)]
    pub runs: Option<usize>,
    /// Override the preset: generation cap per run.
    #[arg(long)]
    pub generations: Option<usize>,
    /// Override the preset: comma-separated function set, e.g. +,-,*,/,sin,cos,pow2,sqrt.
    #[arg(long, value_delimiter = ',')]
    pub functions: Option<Vec<String>>,
    /// Fit a + b·f (linear scaling), overriding the preset.
    #[arg(long)]
    pub linear_scaling: Option<bool>,
    #[arg(long)]
    pub out: PathBuf,
}

fn settings(args: &RegressArgs) -> Result<Settings, Failure> {
    let mut s = Settings::preset(&args.preset).ok_or_else(|| {
        Failure::Input(anyhow::anyhow!("unknown preset `{}`; presets: {}", args.preset, gep::PRESETS.join(", ")))
    })?;
    s.seed = args.seed;
    s.seconds = args.seconds;
    if let Some(t) = args.seconds.filter(|t| !(*t > 0.0)) {
        return Err(Failure::Input(anyhow::anyhow!("--seconds must be positive, got {t}")));
    }
    if !(args.train_fraction > 0.0 && args.train_fraction < 1.0) {
        return Err(Failure::Input(anyhow::anyhow!(
            "--train-fraction must lie in (0, 1), got {}",
            args.train_fraction
        )));
    }
    s.runs = args.runs.unwrap_or(s.runs).max(1);
    s.generations = args.generations.unwrap_or(s.generations);
    s.linear_scaling = args.linear_scaling.unwrap_or(s.linear_scaling);
    if let Some(names) = &args.functions {
        s.functions = names
            .iter()
            .map(|n| {
                Function::from_name(n).ok_or_else(|| {
                    Failure::Input(anyhow::anyhow!(
                        "--functions: unknown function `{n}`; known: +, -, *, /, exp, pow10, ln, log10, pow2…pow9, sqrt, inv, tanh, atan, sin, cos"
                    ))
                })
            })
            .collect::<Result<_, _>>()?;
    }
    Ok(s)
}

pub fn run(args: RegressArgs) -> Result<(), Failure> {
    let settings = settings(&args)?;
    let table =
        dataset::load(&args.data, &args.target, args.inputs.as_deref()).map_err(|e| Failure::Input(e.into()))?;
    // Three ways, so that the validation R² comes from rows that neither
    // trained the model nor chose it off the Pareto front.
    let (train, rest) = table.data.split(args.train_fraction, args.seed);
    let (selection, validation, split) = match &args.validation {
        Some(path) => {
            let v = dataset::load(path, &args.target, Some(&table.inputs)).map_err(|e| Failure::Input(e.into()))?;
            let split = format!(
                "{} training and {} selection rows of {} (seed {}); {} validation rows from {}",
                train.rows(),
                rest.rows(),
                args.data.display(),
                args.seed,
                v.data.rows(),
                path.display()
            );
            (rest, v.data, split)
        }
        None => {
            if rest.rows() < 2 {
                return Err(Failure::Input(anyhow::anyhow!(
                    "{}: {} rows leave too few to both choose and validate a model; give more rows or --validation FILE",
                    args.data.display(),
                    table.data.rows()
                )));
            }
            let (selection, validation) = rest.split(0.5, args.seed.wrapping_add(1));
            let split = format!(
                "three-way random split of {} rows (seed {}): {} training, {} selection (choose the model off the \
                 Pareto front), {} validation (score it)",
                table.data.rows(),
                args.seed,
                train.rows(),
                selection.rows(),
                validation.rows()
            );
            (selection, validation, split)
        }
    };
    if table.skipped_failed > 0 {
        eprintln!("{}: left out {} failed samples", args.data.display(), table.skipped_failed);
    }
    let input_ranges: BTreeMap<String, (f64, f64)> = table
        .inputs
        .iter()
        .zip(&table.data.columns)
        .map(|(n, c)| (n.clone(), c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)))))
        .collect();

    let progress = FitProgress::default();
    let bar = ProgressBar::new(settings.runs as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} GEP {pos}/{len} runs [{elapsed_precise}] {msg}")
            .expect("valid template"),
    );
    let report = std::thread::scope(|scope| {
        let worker = scope.spawn(|| gep::fit(&settings, &train, &selection, &progress));
        // Polled often, shown seldom: a quick fit ends within a second, and
        // the command should not sleep past its end.
        let mut shown: Option<std::time::Instant> = None;
        while !worker.is_finished() {
            if shown.is_none_or(|t| t.elapsed() >= Duration::from_millis(200)) {
                bar.set_position(progress.runs_done.load(std::sync::atomic::Ordering::Relaxed) as u64);
                let nodes = progress.node_evaluations.load(std::sync::atomic::Ordering::Relaxed);
                bar.set_message(format!("{:.2e} node evaluations", nodes as f64));
                shown = Some(std::time::Instant::now());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        worker.join()
    })
    .map_err(|_| Failure::Run(anyhow::anyhow!("the GEP search panicked")))?;
    bar.finish_and_clear();
    let report = report.ok_or_else(|| {
        Failure::Run(anyhow::anyhow!("no individual was finite on every training row of `{}`", args.target))
    })?;

    let model = SavedModel::from_report(
        &args.target,
        &table.inputs,
        &report,
        &settings,
        (train.rows(), selection.rows()),
        &validation,
        split,
        input_ranges,
    );
    write(&args, &model, &report, &train, &validation).map_err(Failure::Run)?;
    println!("{} = {}", model.target, model.expression);
    println!(
        "R² train {:.4}, selection {:.4}, validation {:.4}; RMSE validation {:.4e}; complexity {}; {:.1} s, {:.3e} node evaluations/s",
        model.r2_train,
        model.r2_selection,
        model.r2_validation,
        model.rmse_validation,
        model.complexity,
        report.seconds,
        report.node_evaluations_per_second()
    );
    println!("preset {}; {}", args.preset, model.split);
    println!("wrote {}", args.out.join("model.json").display());
    Ok(())
}

fn write(
    args: &RegressArgs,
    model: &SavedModel,
    report: &gep::FitReport,
    train: &gep::Data,
    validation: &gep::Data,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    output::write_json(&args.out.join("model.json"), &serde_json::to_value(model)?)?;
    for (file, text) in model.exports() {
        output::write_atomic(&args.out.join(file), text.as_bytes())?;
    }
    output::write_atomic(&args.out.join("pareto.csv"), models::front_csv(&report.front, &model.inputs).as_bytes())?;
    for (name, data, r2) in [("train", train, model.r2_train), ("validation", validation, model.r2_validation)] {
        let predicted = data.predict(&model.tree);
        plot::parity_plot_svg(
            &args.out.join(format!("parity_{name}.svg")),
            &format!("{} ({name}, R² = {r2:.3})", model.target),
            &model.target,
            &data.y,
            &predicted,
        )?;
    }
    Ok(())
}
