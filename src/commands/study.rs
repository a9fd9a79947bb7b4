//! `gepdem study thickness`: the adhesive-thickness study of paper §4.4.
//! Each point is kept in the run store OUT/points/ as it finishes
//! (`gepdem::runs`), so an interrupted study resumes where it stopped.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use gepdem::effects::EffectSet;
use gepdem::engine::EngineOptions;
use gepdem::output::{self, plot};
use gepdem::runs::{RunKey, RunStore};
use gepdem::study::{self, SljPoint, ThicknessPoint};
use gepdem::{config, virtual_tests};

use crate::commands::Failure;

#[derive(clap::Subcommand)]
pub enum Study {
    /// The adhesive-thickness study (paper §4.4): G_IC and G_IIC of the
    /// interlaminar models for 0.1–1.0 mm (Fig. 18), and the SLJ peak load
    /// for 0.1–1.4 mm with adherends of 10, 70 and 200 GPa (Fig. 19).
    Thickness(ThicknessArgs),
}

#[derive(clap::Args)]
pub struct ThicknessArgs {
    #[arg(long, default_value = "native")]
    pub engine: String,
    #[command(flatten)]
    pub parameters: crate::commands::ParameterArgs,
    /// Which part: `fracture` (Fig. 18), `slj` (Fig. 19) or `all`.
    #[arg(long, default_value = "all")]
    pub part: String,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Adhesive thicknesses of the fracture part, mm (default: the paper's 0.1–1.0 mm in 0.1 mm steps).
    #[arg(long, value_delimiter = ',', value_name = "MM,...")]
    pub fracture_thicknesses_mm: Option<Vec<f64>>,
    /// Adhesive thicknesses of the SLJ part, mm (default: 0.1, 0.4, 0.9, 1.2, 1.4).
    #[arg(long, value_delimiter = ',', value_name = "MM,...")]
    pub slj_thicknesses_mm: Option<Vec<f64>>,
    /// Adherend Young's moduli of the SLJ part, GPa (default: 70, 10, 200).
    #[arg(long, value_delimiter = ',', value_name = "GPA,...")]
    pub slj_moduli_gpa: Option<Vec<f64>>,
    #[arg(long)]
    pub out: PathBuf,
}

impl ThicknessArgs {
    fn fracture_thicknesses(&self) -> Vec<f64> {
        self.fracture_thicknesses_mm.clone().unwrap_or_else(|| study::FRACTURE_THICKNESSES_MM.to_vec())
    }
    fn slj_cases(&self) -> Vec<(f64, f64)> {
        let thicknesses = self.slj_thicknesses_mm.clone().unwrap_or_else(|| study::SLJ_THICKNESSES_MM.to_vec());
        let moduli = self.slj_moduli_gpa.clone().unwrap_or_else(|| study::SLJ_ADHEREND_MODULI_GPA.to_vec());
        moduli.iter().flat_map(|&e| thicknesses.iter().map(move |&t| (e, t))).collect()
    }
    /// Thicknesses and moduli must be positive and finite; a list is checked before any run.
    fn check_lists(&self) -> Result<(), Failure> {
        let lists = [
            ("--fracture-thicknesses-mm", &self.fracture_thicknesses_mm),
            ("--slj-thicknesses-mm", &self.slj_thicknesses_mm),
            ("--slj-moduli-gpa", &self.slj_moduli_gpa),
        ];
        for (flag, list) in lists {
            if let Some(values) = list {
                if let Some(bad) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                    return Err(Failure::Input(anyhow::anyhow!("{flag}: {bad} is not a positive number")));
                }
            }
        }
        Ok(())
    }
}

pub fn run(study: Study) -> Result<(), Failure> {
    let Study::Thickness(args) = study;
    let (fracture, slj) = match args.part.as_str() {
        "fracture" => (true, false),
        "slj" => (false, true),
        "all" => (true, true),
        other => {
            return Err(Failure::Input(anyhow::anyhow!(
                "--part {other}: the thickness study has `fracture` (Fig. 18), `slj` (Fig. 19) and `all`"
            )))
        }
    };
    args.check_lists()?;
    // Check the parameters once, up front, rather than in every point.
    config::load(args.parameters.params.as_deref(), &args.parameters.set).map_err(|e| Failure::Input(e.into()))?;
    let runs = RunStore::open(&args.out.join("points")).map_err(Failure::Run)?;
    if fracture {
        run_fracture(&args, &runs)?;
    }
    if slj {
        run_slj(&args, &runs)?;
    }
    Ok(())
}

fn progress(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!("{{spinner}} {what} {{pos}}/{{len}} [{{elapsed_precise}}] eta {{eta}}"))
            .expect("valid template"),
    );
    bar
}

/// The parameters of one point: the study's, with `extra` overrides.
fn point_parameters(args: &ThicknessArgs, extra: &[String]) -> Result<config::Parameters, Failure> {
    let mut set = args.parameters.set.clone();
    set.extend_from_slice(extra);
    Ok(config::load(args.parameters.params.as_deref(), &set).map_err(|e| Failure::Input(e.into()))?.parameters)
}

/// The point `label` of `test` at `parameters`, read back from the study's
/// run store if it finished before, otherwise run and kept there: an
/// interrupted study resumes without redoing points, and a study with other
/// parameters, engine, seed or build never reuses them.
fn resumable<T: serde::Serialize + serde::de::DeserializeOwned>(
    runs: &RunStore,
    label: &str,
    args: &ThicknessArgs,
    parameters: &config::Parameters,
    test: &str,
    point: impl FnOnce(virtual_tests::TestOutcome) -> T,
) -> Result<T, Failure> {
    let key = RunKey::new(test, &args.engine, parameters, &EffectSet::none(), args.seed);
    let workdir = runs.dir().join(format!("{label}.engine"));
    let options = EngineOptions { threads: Some(1), workdir: Some(workdir), mpi_ranks: None };
    let kept = runs
        .get_or_run(label, &key, || {
            let outcome = virtual_tests::run_quietly(test, &args.engine, &options, parameters, args.seed)
                .map_err(|e| e.context(format!("{test} at {label}")))?;
            Ok(point(outcome))
        })
        .map_err(Failure::Run)?;
    Ok(kept.value)
}

/// Runs points `0..count` of a study side by side, one per core
/// (`gepdem::runs::side_by_side`); their results in point order, or the first
/// failure (in point order). No point starts after a failure; finished points stay in the run store.
fn side_by_side<T: Send>(count: usize, run: impl Fn(usize) -> Result<T, Failure> + Sync) -> Result<Vec<T>, Failure> {
    let order: Vec<usize> = (0..count).collect();
    gepdem::runs::side_by_side(rayon::current_num_threads(), &order, run).into_iter().flatten().collect()
}

fn run_fracture(args: &ThicknessArgs, runs: &RunStore) -> Result<(), Failure> {
    let thicknesses = args.fracture_thicknesses();
    let bar = progress(thicknesses.len(), "thickness study, interlaminar models");
    let points = side_by_side(thicknesses.len(), |k| {
        let p = fracture_point(args, runs, thicknesses[k]);
        bar.inc(1);
        p
    });
    bar.finish_and_clear();
    let points: Vec<ThicknessPoint> = points?;
    write(&args.out, &points).map_err(Failure::Run)?;
    println!("{:>14} {:>18} {:>19} {:>10}", "thickness (mm)", "G_IC (N/mm)", "G_IIC (N/mm)", "particles");
    for p in &points {
        let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.3}"));
        println!(
            "{:>14} {:>18} {:>19} {:>10}",
            p.thickness_mm,
            f(p.mode_i_fracture_energy_n_per_mm),
            f(p.mode_ii_fracture_energy_n_per_mm),
            p.particles
        );
    }
    println!("wrote {}", args.out.join("thickness.csv").display());
    Ok(())
}

fn fracture_point(args: &ThicknessArgs, runs: &RunStore, thickness_mm: f64) -> Result<ThicknessPoint, Failure> {
    let parameters = point_parameters(args, &[format!("joint.adhesive_thickness_mm={thickness_mm}")])?;
    resumable(runs, &format!("t_{thickness_mm:.2}"), args, &parameters, "interlaminar", |o| {
        let get = |k: &str| o.properties.get(k).copied().flatten();
        ThicknessPoint {
            thickness_mm,
            mode_i_fracture_energy_n_per_mm: get("mode_i_fracture_energy_n_per_mm"),
            mode_ii_fracture_energy_n_per_mm: get("mode_ii_fracture_energy_n_per_mm"),
            normal_peak_traction_mpa: get("normal_peak_traction_mpa"),
            shear_peak_traction_mpa: get("shear_peak_traction_mpa"),
            particles: o.particles,
        }
    })
}

fn run_slj(args: &ThicknessArgs, runs: &RunStore) -> Result<(), Failure> {
    let cases = args.slj_cases();
    let bar = progress(cases.len(), "thickness study, single-lap joints");
    let points = side_by_side(cases.len(), |k| {
        let (e, t) = cases[k];
        let p = slj_point(args, runs, e, t);
        bar.inc(1);
        p
    });
    bar.finish_and_clear();
    let points: Vec<SljPoint> = points?;
    write_slj(&args.out, &points).map_err(Failure::Run)?;
    println!("{:>10} {:>14} {:>14} {:>12}", "E (GPa)", "thickness (mm)", "peak load (N)", "failure");
    for p in &points {
        let load = p.peak_load_n.map_or("-".into(), |v| format!("{v:.1}"));
        println!("{:>10} {:>14} {:>14} {:>12}", p.adherend_modulus_gpa, p.thickness_mm, load, p.failure_mode);
    }
    println!("wrote {}", args.out.join("slj_thickness.csv").display());
    Ok(())
}

fn slj_point(args: &ThicknessArgs, runs: &RunStore, modulus_gpa: f64, thickness_mm: f64) -> Result<SljPoint, Failure> {
    let parameters = point_parameters(
        args,
        &[format!("joint.adhesive_thickness_mm={thickness_mm}"), format!("joint.adherend_modulus_gpa={modulus_gpa}")],
    )?;
    resumable(runs, &format!("slj_e{modulus_gpa}_t{thickness_mm:.2}"), args, &parameters, "slj", |o| {
        let get = |k: &str| o.properties.get(k).copied().flatten();
        let d = o.curve.column("displacement_mm").unwrap_or_default();
        let load = o.curve.column("load_n").unwrap_or_default();
        SljPoint {
            thickness_mm,
            adherend_modulus_gpa: modulus_gpa,
            peak_load_n_per_mm: get("peak_load_n_per_mm"),
            peak_load_n: get("peak_load_n"),
            displacement_at_peak_mm: get("displacement_at_peak_mm"),
            failure_mode: o.labels.get("failure_mode").cloned().unwrap_or_default(),
            particles: o.particles,
            curve_mm_n: d.into_iter().zip(load).collect(),
        }
    })
}

fn write_slj(out: &Path, points: &[SljPoint]) -> anyhow::Result<()> {
    output::write_atomic(&out.join("slj_thickness.csv"), study::slj_csv(points).as_bytes())?;
    let mut moduli: Vec<f64> = Vec::new();
    for p in points {
        if !moduli.contains(&p.adherend_modulus_gpa) {
            moduli.push(p.adherend_modulus_gpa);
        }
    }
    let mut series: Vec<plot::Series> = moduli
        .iter()
        .map(|&e| plot::Series {
            label: format!("adherend E = {e} GPa"),
            points: points
                .iter()
                .filter(|p| p.adherend_modulus_gpa == e)
                .filter_map(|p| p.peak_load_n.map(|v| (p.thickness_mm, v)))
                .collect(),
        })
        .collect();
    let (lo, hi) = study::PAPER_SLJ_PEAK_LOAD_N;
    for (label, v) in [("paper, §4.4: 680 N", lo), ("paper, §4.4: 750 N", hi)] {
        series.push(plot::Series { label: label.into(), points: vec![(0.1, v), (study::PAPER_SLJ_FLAT_UP_TO_MM, v)] });
    }
    plot::line_plot_svg(
        &out.join("slj_peak_load_vs_thickness.svg"),
        &plot::LinePlot {
            title: "SLJ peak load against adhesive thickness (Fig. 19)",
            x_label: "adhesive thickness (mm)",
            y_label: "peak load (N)",
            series,
        },
    )?;
    for &e in &moduli {
        let curves = points
            .iter()
            .filter(|p| p.adherend_modulus_gpa == e)
            .map(|p| plot::Series { label: format!("{} mm", p.thickness_mm), points: p.curve_mm_n.clone() })
            .collect();
        plot::line_plot_svg(
            &out.join(format!("slj_load_displacement_e{e}gpa.svg")),
            &plot::LinePlot {
                title: &format!("SLJ load–displacement, adherend E = {e} GPa (Fig. 19)"),
                x_label: "grip displacement (mm)",
                y_label: "load (N)",
                series: curves,
            },
        )?;
    }
    let flatness: serde_json::Map<String, serde_json::Value> =
        moduli.iter().map(|&e| (format!("{e}"), json!(study::slj_flatness(points, e)))).collect();
    output::write_json(
        &out.join("slj_thickness.json"),
        &json!({
            "points": points.iter().map(|p| json!({
                "adherend_modulus_gpa": p.adherend_modulus_gpa,
                "thickness_mm": p.thickness_mm,
                "peak_load_n": p.peak_load_n,
                "peak_load_n_per_mm": p.peak_load_n_per_mm,
                "displacement_at_peak_mm": p.displacement_at_peak_mm,
                "failure_mode": p.failure_mode,
                "particles": p.particles,
            })).collect::<Vec<_>>(),
            "peak_load_max_over_min_up_to_0_9_mm_by_modulus_gpa": flatness,
            "paper_peak_load_n": study::PAPER_SLJ_PEAK_LOAD_N,
        }),
    )
}

fn write(out: &Path, points: &[ThicknessPoint]) -> anyhow::Result<()> {
    output::write_atomic(&out.join("thickness.csv"), study::csv(points).as_bytes())?;
    let series = |label: &str, pick: fn(&ThicknessPoint) -> Option<f64>| plot::Series {
        label: label.into(),
        points: points.iter().filter_map(|p| pick(p).map(|v| (p.thickness_mm, v))).collect(),
    };
    let paper =
        plot::Series { label: "paper, Fig. 18(a) values quoted in §4.4".into(), points: study::PAPER_MODE_I.to_vec() };
    plot::line_plot_svg(
        &out.join("fracture_energy_vs_thickness.svg"),
        &plot::LinePlot {
            title: "Fracture energy against adhesive thickness (interlaminar models)",
            x_label: "adhesive thickness (mm)",
            y_label: "fracture energy (N/mm)",
            series: vec![
                series("G_IC, normal model", |p| p.mode_i_fracture_energy_n_per_mm),
                series("G_IIC, shear model", |p| p.mode_ii_fracture_energy_n_per_mm),
                paper,
            ],
        },
    )?;
    let modes: Vec<f64> = points.iter().filter_map(|p| p.mode_i_fracture_energy_n_per_mm).collect();
    let shear: Vec<f64> = points.iter().filter_map(|p| p.mode_ii_fracture_energy_n_per_mm).collect();
    output::write_json(
        &out.join("thickness.json"),
        &json!({
            "points": points,
            "mode_i_rises_with_thickness": study::rises(&modes),
            "mode_ii_rises_with_thickness": study::rises(&shear),
            "paper_mode_i_n_per_mm": study::PAPER_MODE_I,
        }),
    )
}
