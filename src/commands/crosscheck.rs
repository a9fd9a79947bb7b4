//! `gepdem crosscheck`: one virtual experiment on several engines, their
//! properties compared against the first engine's within per-property tolerances.

use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;

use gepdem::config;
use gepdem::engine::EngineOptions;
use gepdem::output::{self, plot};
use gepdem::virtual_tests;

use crate::commands::Failure;

#[derive(clap::Args)]
pub struct CrosscheckArgs {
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

pub fn run(args: CrosscheckArgs) -> Result<(), Failure> {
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
