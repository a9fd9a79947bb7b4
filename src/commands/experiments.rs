//! `gepdem experiments`: check an experiments folder, or reduce its lab
//! curves to the properties the tests are run for (`experiments reduce`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use serde_json::json;

use crate::commands::Failure;
use gepdem::experiments::{self, Experiments, Quantity};
use gepdem::output::{self, plot};
use gepdem::reduction::lab::{self, TestReduction};

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ExperimentsCommand {
    #[command(subcommand)]
    action: Option<Action>,
    /// The folder holding manifest.toml (docs/experiments.md).
    #[arg(long)]
    experiments: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Action {
    /// Reduce every test's curves: OUT/reduce.json, OUT/properties.csv and plots per test.
    Reduce {
        #[arg(long)]
        experiments: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(c: ExperimentsCommand) -> Result<(), Failure> {
    match (c.action, c.experiments) {
        (Some(Action::Reduce { experiments, out }), _) => reduce(&experiments, &out),
        (None, Some(dir)) => check(&dir),
        (None, None) => Err(Failure::Input(anyhow::anyhow!(
            "give --experiments DIR to check a folder, or `experiments reduce --experiments DIR --out DIR`"
        ))),
    }
}

fn load(dir: &Path) -> Result<Experiments, Failure> {
    experiments::load(dir).map_err(|e| Failure::Input(e.into()))
}

fn check(dir: &Path) -> Result<(), Failure> {
    let e = load(dir)?;
    println!(
        "{}: {} tests{}",
        dir.display(),
        e.tests.len(),
        if e.description.is_empty() { String::new() } else { format!(" ({})", e.description) }
    );
    for t in &e.tests {
        let points: usize = t.curves.iter().map(|c| c.x.len()).sum();
        println!(
            "  {:<16} --test {:<12} {:<11} {} specimens, {} points, {} against {}",
            t.name,
            t.entry.test,
            t.entry.role.to_string(),
            t.curves.len(),
            points,
            t.curves[0].y_column,
            t.curves[0].x_column
        );
    }
    Ok(())
}

/// The unit a property's name ends in, spelt for a reader.
fn unit_of(property: &str) -> &'static str {
    const UNITS: [(&str, &str); 12] = [
        ("_mj_m3", "MJ/m^3"),
        ("_mpa", "MPa"),
        ("_gpa", "GPa"),
        ("_mm_per_n_per_mm", "mm/(N/mm)"),
        ("_n_per_mm_per_mm", "N/mm per mm"),
        ("_n_mm_per_mm", "N mm/mm"),
        ("_n_per_mm", "N/mm"),
        ("_n_mm", "N mm"),
        ("_mm", "mm"),
        ("_n", "N"),
        ("strain", "-"),
        ("", "-"),
    ];
    UNITS.iter().find(|(suffix, _)| property.ends_with(suffix)).map_or("-", |u| u.1)
}

fn reduce(dir: &Path, out: &Path) -> Result<(), Failure> {
    let e = load(dir)?;
    let manifest = dir.join(experiments::MANIFEST);
    let reductions: Vec<TestReduction> = e
        .tests
        .iter()
        .map(|t| {
            lab::reduce(t).map_err(|r| {
                Failure::Input(anyhow::anyhow!("{}:{}: [tests.{}] {}", manifest.display(), r.line, r.test, r.message))
            })
        })
        .collect::<Result<_, _>>()?;

    // Everything is reduced before anything is written; the files go to a
    // staging folder first, so a failure leaves no half-written result.
    let staging = out.join(".reduce.partial");
    let io = |e: anyhow::Error| Failure::Run(e);
    std::fs::create_dir_all(&staging).with_context(|| format!("cannot create {}", staging.display())).map_err(io)?;
    let mut csv = String::from("test,test_type,role,specimen,property,unit,value\n");
    let mut tests_json = Vec::new();
    for (t, r) in e.tests.iter().zip(&reductions) {
        for s in &r.specimens {
            for (name, value) in &s.properties {
                let shown = value.map_or(String::new(), |v| format!("{v:.6e}"));
                csv.push_str(&format!(
                    "{},{},{},{},{name},{},{shown}\n",
                    r.name,
                    r.test,
                    r.role,
                    Path::new(&s.file).file_name().map_or(s.file.clone(), |f| f.to_string_lossy().into_owned()),
                    unit_of(name)
                ));
            }
        }
        let summary: serde_json::Map<String, serde_json::Value> = r
            .summary
            .iter()
            .map(|(k, s)| {
                (k.clone(), json!({"mean": s.mean, "std_dev": s.std_dev, "specimens": s.specimens, "of": s.of, "unit": unit_of(k)}))
            })
            .collect();
        tests_json.push(json!({
            "name": r.name, "test": r.test, "role": r.role,
            "specimen_dimensions_mm": t.entry.specimen,
            "specimens": r.specimens, "summary": summary,
        }));
        write_plots(&staging, t, r).map_err(io)?;
    }
    let doc = json!({
        "experiments": dir.display().to_string(),
        "description": e.description,
        "tests": tests_json,
    });
    output::write_json(&staging.join("reduce.json"), &doc).map_err(io)?;
    output::write_atomic(&staging.join("properties.csv"), csv.as_bytes()).map_err(io)?;
    for entry in std::fs::read_dir(&staging).context("cannot list the staging folder").map_err(io)? {
        let entry = entry.context("cannot list the staging folder").map_err(io)?;
        let to = out.join(entry.file_name());
        std::fs::rename(entry.path(), &to)
            .with_context(|| format!("cannot move {} into place", to.display()))
            .map_err(io)?;
    }
    std::fs::remove_dir(&staging).ok();
    for r in &reductions {
        println!("{} ({}, {}): {} specimens", r.name, r.test, r.role, r.specimens.len());
        for (k, s) in &r.summary {
            println!("  {k:<42} {:>12.5} ± {:<10.4} {} ({}/{})", s.mean, s.std_dev, unit_of(k), s.specimens, s.of);
        }
    }
    println!("wrote {}", out.join("reduce.json").display());
    Ok(())
}

/// Every specimen's load–displacement as the machine wrote it, and the R-curves of DCB and ENF.
fn write_plots(dir: &Path, t: &experiments::ExperimentTest, r: &TestReduction) -> anyhow::Result<()> {
    let short = |f: &Path| f.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let raw = &t.curves[0].raw;
    let axis = |q: Option<Quantity>| match q {
        Some(Quantity::Strain) => ("strain (-)", 1.0),
        Some(Quantity::Displacement) => ("displacement (mm)", 1e3),
        Some(Quantity::Stress) => ("stress (MPa)", 1e-6),
        Some(Quantity::Load) => ("load (N)", 1.0),
        Some(Quantity::LoadPerWidth) | None => ("load per width (N/mm)", 1e-3),
    };
    let ((x_label, xs), (y_label, ys)) = (axis(raw.x_quantity), axis(raw.y_quantity));
    let series = t
        .curves
        .iter()
        .map(|c| plot::Series {
            label: short(&c.file),
            points: c.raw.x.iter().zip(&c.raw.y).map(|(x, y)| (x * xs, y * ys)).collect(),
        })
        .collect();
    let title = format!("{} ({}): as recorded", t.name, t.entry.test);
    plot::line_plot_svg(
        &dir.join(format!("{}_recorded.svg", t.name)),
        &plot::LinePlot { title: &title, x_label, y_label, series },
    )?;
    if r.specimens.iter().any(|s| s.r_curve.is_some()) {
        let series = r
            .specimens
            .iter()
            .filter_map(|s| {
                let rc = s.r_curve.as_ref()?;
                Some(plot::Series {
                    label: short(Path::new(&s.file)),
                    points: rc
                        .equivalent_crack_mm
                        .iter()
                        .copied()
                        .zip(rc.energy_release_rate_n_per_mm.iter().copied())
                        .collect(),
                })
            })
            .collect();
        let title = format!("{} ({}): R-curve by CBBM", t.name, t.entry.test);
        plot::line_plot_svg(
            &dir.join(format!("{}_r_curve.svg", t.name)),
            &plot::LinePlot {
                title: &title,
                x_label: "equivalent crack length a_e (mm)",
                y_label: "energy release rate G (N/mm)",
                series,
            },
        )?;
    }
    Ok(())
}
