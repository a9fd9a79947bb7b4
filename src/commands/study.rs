//! `gepdem study thickness`: the adhesive-thickness study of paper §4.4.
//! Each point is kept in OUT/points/ as it finishes, so an interrupted study
//! resumes where it stopped.

use std::path::{Path, PathBuf};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;

use gepdem::engine::EngineOptions;
use gepdem::output::{self, plot};
use gepdem::study::{self, ThicknessPoint};
use gepdem::{config, virtual_tests};

use crate::Failure;

#[derive(clap::Subcommand)]
pub enum Study {
    /// G_IC and G_IIC of the interlaminar models for adhesive thicknesses 0.1–1.0 mm (Fig. 18).
    Thickness(ThicknessArgs),
}

#[derive(clap::Args)]
pub struct ThicknessArgs {
    #[arg(long, default_value = "native")]
    pub engine: String,
    #[command(flatten)]
    pub parameters: crate::commands::ParameterArgs,
    /// Which part: `fracture` (Fig. 18); `slj` (Fig. 19) needs the single-lap-joint test, not built yet.
    #[arg(long, default_value = "fracture")]
    pub part: String,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(study: Study) -> Result<(), Failure> {
    let Study::Thickness(args) = study;
    if args.part != "fracture" {
        return Err(Failure::Input(anyhow::anyhow!(
            "--part {}: the thickness study has `fracture` (Fig. 18); the SLJ part (Fig. 19) waits for the slj test",
            args.part
        )));
    }
    // Check the parameters once, up front, rather than in every point.
    config::load(args.parameters.params.as_deref(), &args.parameters.set).map_err(|e| Failure::Input(e.into()))?;
    let points_dir = args.out.join("points");
    std::fs::create_dir_all(&points_dir)
        .with_context(|| format!("cannot create {}", points_dir.display()))
        .map_err(Failure::Run)?;
    let bar = ProgressBar::new(study::FRACTURE_THICKNESSES_MM.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} thickness study {pos}/{len} [{elapsed_precise}] eta {eta}")
            .expect("valid template"),
    );
    let points: Vec<Result<ThicknessPoint, Failure>> = study::FRACTURE_THICKNESSES_MM
        .par_iter()
        .map(|&t| {
            let p = point(&args, &points_dir, t);
            bar.inc(1);
            p
        })
        .collect();
    bar.finish_and_clear();
    let points: Vec<ThicknessPoint> = points.into_iter().collect::<Result<_, _>>()?;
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

fn point(args: &ThicknessArgs, dir: &Path, thickness_mm: f64) -> Result<ThicknessPoint, Failure> {
    let file = dir.join(format!("t_{thickness_mm:.2}.json"));
    if let Ok(text) = std::fs::read_to_string(&file) {
        if let Ok(done) = serde_json::from_str::<serde_json::Value>(&text) {
            if let Some(p) = from_json(&done) {
                return Ok(p);
            }
        }
    }
    let mut set = args.parameters.set.clone();
    set.push(format!("joint.adhesive_thickness_mm={thickness_mm}"));
    let parameters =
        config::load(args.parameters.params.as_deref(), &set).map_err(|e| Failure::Input(e.into()))?.parameters;
    let options = EngineOptions {
        threads: Some(1),
        workdir: Some(dir.join(format!("engine_{thickness_mm:.2}"))),
        mpi_ranks: None,
    };
    let o = virtual_tests::run_quietly("interlaminar", &args.engine, &options, &parameters, args.seed)
        .map_err(|e| Failure::Run(e.context(format!("thickness {thickness_mm} mm"))))?;
    let get = |k: &str| o.properties.get(k).copied().flatten();
    let p = ThicknessPoint {
        thickness_mm,
        mode_i_fracture_energy_n_per_mm: get("mode_i_fracture_energy_n_per_mm"),
        mode_ii_fracture_energy_n_per_mm: get("mode_ii_fracture_energy_n_per_mm"),
        normal_peak_traction_mpa: get("normal_peak_traction_mpa"),
        shear_peak_traction_mpa: get("shear_peak_traction_mpa"),
        particles: o.particles,
    };
    output::write_json(&file, &json!({ "point": p, "engine": args.engine, "seed": args.seed }))
        .map_err(Failure::Run)?;
    Ok(p)
}

fn from_json(v: &serde_json::Value) -> Option<ThicknessPoint> {
    let p = &v["point"];
    let f = |k: &str| p[k].as_f64();
    Some(ThicknessPoint {
        thickness_mm: f("thickness_mm")?,
        mode_i_fracture_energy_n_per_mm: f("mode_i_fracture_energy_n_per_mm"),
        mode_ii_fracture_energy_n_per_mm: f("mode_ii_fracture_energy_n_per_mm"),
        normal_peak_traction_mpa: f("normal_peak_traction_mpa"),
        shear_peak_traction_mpa: f("shear_peak_traction_mpa"),
        particles: p["particles"].as_u64()? as usize,
    })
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
