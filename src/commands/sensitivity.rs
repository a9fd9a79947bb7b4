//! `gepdem sensitivity`: one-at-a-time sweeps about the base point (Table 4
//! by default) and Sobol indices, computed on the SR models of a directory.

use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;

use gepdem::models::{self, SavedModel};
use gepdem::output::{self, plot};
use gepdem::{config, sensitivity};

use crate::commands::Failure;

/// Values along each one-at-a-time sweep.
const SWEEP_POINTS: usize = 41;

#[derive(clap::Args)]
pub struct SensitivityArgs {
    /// Directory of models written by `gepdem regress` (model.json, or one sub-directory per target).
    #[arg(long)]
    pub models: PathBuf,
    #[command(flatten)]
    pub parameters: crate::commands::ParameterArgs,
    /// Base samples of the Sobol estimate (n·(d+2) model evaluations).
    #[arg(long, default_value_t = 1 << 15)]
    pub sobol_samples: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: SensitivityArgs) -> Result<(), Failure> {
    let loaded = models::load_dir(&args.models).map_err(|e| Failure::Input(e.into()))?;
    let base = config::load(args.parameters.params.as_deref(), &args.parameters.set)
        .map_err(|e| Failure::Input(e.into()))?
        .parameters;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))
        .map_err(Failure::Run)?;
    let mut report = serde_json::Map::new();
    let mut csv = String::from(
        "target,parameter,parameter_min,parameter_max,base_value,contribution_range,sobol_first,sobol_total\n",
    );
    for (target, (path, model)) in &loaded {
        let base_point: Vec<f64> = model
            .inputs
            .iter()
            .map(|k| {
                config::numeric_value(&base, k).ok_or_else(|| {
                    Failure::Input(anyhow::anyhow!(
                        "{}: input `{k}` is not a numeric parameter of the base set",
                        path.display()
                    ))
                })
            })
            .collect::<Result<_, _>>()?;
        let ranges = input_ranges(model).map_err(|e| Failure::Input(anyhow::anyhow!("{}: {e}", path.display())))?;
        let f = |x: &[f64]| model.tree.evaluate(x);
        let sweeps = sensitivity::one_at_a_time(&f, &base_point, &ranges, SWEEP_POINTS);
        let sobol = sensitivity::sobol(&f, &ranges, args.sobol_samples, args.seed);
        println!("{target} (model R² validation {:.3}):", model.r2_validation);
        println!("  {:18} {:>12} {:>10} {:>10}", "parameter", "OAT range", "Sobol S1", "Sobol ST");
        let mut parameters = serde_json::Map::new();
        for (i, name) in model.inputs.iter().enumerate() {
            println!("  {name:18} {:12.4} {:10.3} {:10.3}", sweeps[i].contribution, sobol.first[i], sobol.total[i]);
            csv.push_str(&format!(
                "{target},{name},{},{},{},{:.6e},{:.6},{:.6}\n",
                ranges[i].0, ranges[i].1, base_point[i], sweeps[i].contribution, sobol.first[i], sobol.total[i]
            ));
            parameters.insert(
                name.clone(),
                json!({
                    "range": ranges[i],
                    "base_value": base_point[i],
                    "contribution_range": sweeps[i].contribution,
                    "sweep": sweeps[i].points,
                    "sobol_first": sobol.first[i],
                    "sobol_total": sobol.total[i],
                }),
            );
        }
        report.insert(
            target.clone(),
            json!({ "model": path, "sobol_samples": args.sobol_samples, "non_finite_samples": sobol.non_finite, "parameters": parameters }),
        );
        // Sweeps on a shared axis: each input's position within its range, 0 to 1.
        let series = model
            .inputs
            .iter()
            .zip(&sweeps)
            .zip(&ranges)
            .map(|((name, s), &(lo, hi))| plot::Series {
                label: name.clone(),
                points: s.points.iter().map(|&(v, y)| ((v - lo) / (hi - lo), y)).collect(),
            })
            .collect();
        plot::line_plot_svg(
            &args.out.join(format!("oat_{target}.svg")),
            &plot::LinePlot {
                title: &format!("{target}: one parameter at a time about the base point"),
                x_label: "position of the parameter in its range (0 = min, 1 = max)",
                y_label: target,
                series,
            },
        )
        .map_err(Failure::Run)?;
    }
    output::write_json(&args.out.join("sensitivity.json"), &serde_json::Value::Object(report)).map_err(Failure::Run)?;
    output::write_atomic(&args.out.join("sensitivity.csv"), csv.as_bytes()).map_err(Failure::Run)?;
    println!("wrote {}", args.out.join("sensitivity.json").display());
    Ok(())
}

/// The ranges the model was fitted over, in input order.
pub fn input_ranges(model: &SavedModel) -> Result<Vec<(f64, f64)>, String> {
    model
        .inputs
        .iter()
        .map(|k| model.input_ranges.get(k).copied().ok_or_else(|| format!("no recorded range for input `{k}`")))
        .collect()
}
