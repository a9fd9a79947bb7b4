//! The report of a `reproduce` run: reads what the stages wrote, sets our
//! numbers beside the paper's, and renders one self-contained HTML file.
//! Loading (files) and building (sections from loaded values) are kept apart
//! from rendering (output::html).

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::plan::{self, Budget, Settings};
use crate::output::html::{self, Document, Section};
use crate::output::{self, plot};
use crate::paper;

/// A numeric CSV written by gepdem: header names and rows.
struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Csv {
    fn read(path: &Path) -> Option<Csv> {
        let text = std::fs::read_to_string(path).ok()?;
        let mut lines = text.lines();
        let header = lines.next()?.split(',').map(|s| s.trim().to_string()).collect();
        let rows = lines.map(|l| l.split(',').map(|v| v.trim().parse().unwrap_or(f64::NAN)).collect()).collect();
        Some(Csv { header, rows })
    }
    fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r.get(k).copied().unwrap_or(f64::NAN)).collect())
    }
}

fn json(out: &Path, rel: &[&str]) -> Option<Value> {
    let path: PathBuf = rel.iter().fold(out.to_path_buf(), |p, r| p.join(r));
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

fn svg(out: &Path, rel: &[&str]) -> Option<String> {
    let path: PathBuf = rel.iter().fold(out.to_path_buf(), |p, r| p.join(r));
    html::svg_element(&std::fs::read_to_string(path).ok()?)
}

fn text(out: &Path, rel: &[&str]) -> Option<String> {
    let path: PathBuf = rel.iter().fold(out.to_path_buf(), |p, r| p.join(r));
    std::fs::read_to_string(path).ok()
}

fn num(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "–".into(),
    }
}

fn diff(ours: Option<f64>, paper: f64) -> String {
    match ours {
        Some(o) if o.is_finite() && paper != 0.0 => format!("{:+.1} %", 100.0 * (o - paper) / paper),
        _ => "–".into(),
    }
}

fn range_of(values: &[f64]) -> Option<(f64, f64)> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return None;
    }
    Some(finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v))))
}

/// Samples' curves, thinned to at most `points` points each and `curves` curves.
fn sample_curves(campaign: &Path, x: &str, y: &str, curves: usize, points: usize) -> Vec<Vec<(f64, f64)>> {
    let Ok(entries) = std::fs::read_dir(campaign.join("samples")) else { return Vec::new() };
    // The folder holds the samples' own folders beside their run-store files.
    let mut dirs: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
    dirs.sort();
    dirs.iter()
        .take(curves)
        .filter_map(|d| {
            let csv = Csv::read(&d.join("curve.csv"))?;
            let (xs, ys) = (csv.column(x)?, csv.column(y)?);
            let every = (xs.len() / points).max(1);
            Some(xs.iter().zip(&ys).step_by(every).map(|(&a, &b)| (a, b)).collect())
        })
        .collect()
}

/// Running integral of traction over separation (MPa·mm = N/mm).
fn cumulative_energy(curve: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut g = 0.0;
    let mut out = vec![(curve.first().map_or(0.0, |p| p.0), 0.0)];
    for w in curve.windows(2) {
        g += 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0);
        out.push((w[1].0, g));
    }
    out
}

/// Draws the figures no stage drew: the Fig. 6 stress–strain cloud and the
/// Fig. 11 separation–fracture-energy curves, into the report stage folder.
pub fn draw_clouds(out: &Path) -> anyhow::Result<()> {
    let dir = out.join(plan::REPORT);
    std::fs::create_dir_all(&dir)?;
    let bulk = out.join(plan::BULK_CAMPAIGN).join("campaign");
    let series = sample_curves(&bulk, "eng_strain", "eng_stress_mpa", 300, 120)
        .into_iter()
        .map(|points| plot::Series { label: String::new(), points })
        .collect();
    plot::line_plot_svg(
        &dir.join("stress_strain_cloud.svg"),
        &plot::LinePlot {
            title: "Bulk campaign: engineering stress–strain (Fig. 6)",
            x_label: "engineering strain (–)",
            y_label: "engineering stress (MPa)",
            series,
        },
    )?;
    let inter = out.join(plan::INTERLAMINAR_CAMPAIGN).join("campaign");
    for (mode, x, y, reference) in [
        ("normal", "normal_separation_mm", "normal_traction_mpa", paper::TABLE5_AL_MODE_I_N_PER_MM),
        ("shear", "shear_separation_mm", "shear_traction_mpa", paper::TABLE5_AL_MODE_II_N_PER_MM),
    ] {
        let curves = sample_curves(&inter, x, y, 100, 150);
        let x_max = curves.iter().flat_map(|c| c.iter().map(|p| p.0)).fold(0.0f64, f64::max);
        let mut series: Vec<plot::Series> =
            curves.iter().map(|c| plot::Series { label: String::new(), points: cumulative_energy(c) }).collect();
        series.push(plot::Series {
            label: format!("Table 5, AL–AL: {reference} N/mm"),
            points: vec![(0.0, reference), (x_max, reference)],
        });
        plot::line_plot_svg(
            &dir.join(format!("fracture_energy_{mode}.svg")),
            &plot::LinePlot {
                title: &format!("Interlaminar campaign: {mode} separation–fracture energy (Fig. 11)"),
                x_label: &format!("{mode} separation (mm)"),
                y_label: "fracture energy (N/mm)",
                series,
            },
        )?;
    }
    Ok(())
}

fn stage_times(out: &Path) -> Vec<Vec<String>> {
    let settings = Settings { quick: true, ..Default::default() };
    plan::stages(&settings, &Default::default())
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let record = json(out, &[s.folder, "stage.json"]);
            let wall = record.as_ref().and_then(|r| r["wall_s"].as_f64());
            let notes = record
                .as_ref()
                .and_then(|r| r["notes"].as_array().cloned())
                .unwrap_or_default()
                .iter()
                .filter_map(|n| n.as_str().map(String::from))
                .collect::<Vec<_>>()
                .join("; ");
            let wall = if s.folder == plan::REPORT { "this page".into() } else { num(wall, 1) };
            vec![format!("{}. {}", i + 1, s.title), s.folder.into(), wall, notes]
        })
        .collect()
}

fn model_r2(out: &Path, folder: &str, target: &str) -> (Option<f64>, Option<f64>, Option<String>) {
    let m = json(out, &[folder, target, "model.json"]);
    let r2 = |k: &str| m.as_ref().and_then(|m| m[k].as_f64());
    let formula = text(out, &[folder, target, "formula.txt"]).map(|t| t.trim().to_string());
    (r2("r2_train"), r2("r2_validation"), formula)
}

fn calibration_table(c: &Value) -> Vec<Vec<String>> {
    let Some(targets) = c["targets"].as_object() else { return Vec::new() };
    targets
        .iter()
        .map(|(k, t)| {
            let t = t.as_f64();
            let predicted = c["predicted"][k].as_f64();
            let achieved = c["achieved"][k].as_f64();
            vec![k.clone(), num(t, 3), num(predicted, 3), num(achieved, 3), t.map_or("–".into(), |t| diff(achieved, t))]
        })
        .collect()
}

/// The summary's account of where this run departs from the paper, every
/// number in it read from this run's files.
fn why_ours_differ(
    settings: &Settings,
    bulk_cal: &Value,
    inter_cal: &Value,
    param: &dyn Fn(&str) -> Option<f64>,
    slj_al_al_n: Option<f64>,
) -> String {
    let mut parts = vec![format!(
        "Why ours differ. (1) The ranges of Fig. 6 come from PFC's 3D-like packings; ours are 2D discs on gepdem's \
         solver{}.",
        if settings.quick { ", and this quick run's coarse r_min narrows them further" } else { "" }
    )];
    // (2) The calibrated set against Table 4: the parameter furthest from it,
    // among those the budget leaves free (a quick run fixes r_min).
    let fixed =
        |key: &str| Budget::of(settings).model.iter().any(|o| o.split('=').next().is_some_and(|k| k.ends_with(key)));
    let furthest = paper::TABLE4
        .iter()
        .filter(|(_, key, _)| !fixed(key))
        .filter_map(|(label, key, value)| {
            let ours = param(key).or_else(|| bulk_cal["parameters"][key].as_f64())?;
            Some((label, *value, ours, (ours / value - 1.0).abs()))
        })
        .max_by(|a, b| a.3.total_cmp(&b.3));
    if let Some((label, table4, ours, off)) = furthest {
        parts.push(if settings.experiments.is_some() {
            format!(
                "(2) The targets are the user's experiments, so the calibrated set is their adhesive's, not Table 4's: \
                 it departs from Table 4 by up to {:.0} % ({label}: {ours:.3} against {table4}).",
                100.0 * off
            )
        } else {
            format!(
                "(2) The bulk targets are Table 4's own properties in this model, yet the calibrated set departs from \
                 Table 4 by up to {:.0} % ({label}: {ours:.3} against {table4}): where the UT properties barely depend \
                 on a parameter (see the Sobol indices), several sets give the same curve and the calibration returns \
                 one of them.",
                100.0 * off
            )
        });
    }
    // (3) Which fracture energies the interlaminar calibration kept, and what the other came to.
    let targets = inter_cal["targets"].as_object();
    let achieved = |k: &str| inter_cal["achieved"][k].as_f64();
    let (g1, g2) = (plan::FRACTURE_PROPERTIES[0], plan::FRACTURE_PROPERTIES[1]);
    let kept_both = targets.is_some_and(|t| t.contains_key(g1) && t.contains_key(g2));
    let mode_ii = achieved(g2);
    let table5_ii = paper::TABLE5_AL_MODE_II_N_PER_MM;
    match (targets.is_some(), kept_both, mode_ii) {
        (false, ..) if settings.experiments.is_some() => parts.push(
            "(3) The experiments have no normal or shear test to calibrate on, so the interlaminar stage kept the \
             bulk calibration (Table 5 is Teroson MS 9399's, not a target for another adhesive)."
                .into(),
        ),
        (false, ..) => parts.push("(3) The interlaminar calibration left no record.".into()),
        (true, true, _) => parts.push(format!(
            "(3) The interlaminar calibration fitted G_IC and G_IIC together: {} and {} N/mm.",
            num(achieved(g1), 3),
            num(mode_ii, 3)
        )),
        (true, false, g) => parts.push(format!(
            "(3) One set of (K, f_r, β) did not give both fracture energies at once (docs/interlaminar.md), so the \
             calibration kept G_IC ({} N/mm); G_IIC came to {} N/mm, {} against Table 5's {table5_ii}.",
            num(achieved(g1), 3),
            num(g, 3),
            diff(g, table5_ii)
        )),
    }
    let (lo, hi) = paper::PAPER_SLJ_PEAK_LOAD_N;
    if let Some(p) = slj_al_al_n {
        let against = if p < lo {
            format!("{:.1} % below the low end", 100.0 * (1.0 - p / lo))
        } else if p > hi {
            format!("{:.1} % above the high end", 100.0 * (p / hi - 1.0))
        } else {
            "inside it".to_string()
        };
        parts.push(format!(
            "(4) The AL–AL SLJ at 0.56 mm peaks at {p:.0} N against the paper's {lo}–{hi} N ({against}); the SLJ is \
             predicted, nothing is fitted to it."
        ));
    }
    parts.join(" ")
}

/// Which campaign box a stage used, as its design's description says: the
/// user's design file, the box derived from the lab, or the built-in one.
fn design_description(out: &Path, settings: &Settings, design: &str, folder: &str) -> String {
    let written = out.join(folder).join("designs.toml");
    let (file, text) = match std::fs::read_to_string(&written) {
        Ok(t) => (written, t),
        Err(_) => {
            match settings.design_file.as_ref().and_then(|f| std::fs::read_to_string(f).ok().map(|t| (f.clone(), t))) {
                Some(found) => found,
                None => return format!("the built-in `{design}` design (data/designs.toml)"),
            }
        }
    };
    let shown = file.display().to_string();
    match crate::campaign::design(design, Some((&shown, &text))) {
        Ok(d) if file.starts_with(out) => d.description,
        Ok(d) => format!("{} (from {shown})", d.description),
        Err(_) => format!("the built-in `{design}` design (data/designs.toml)"),
    }
}

/// The user's tests one by one: the lab curves beside the calibrated model's,
/// the lab's reduced properties beside the model's, and each phase's lab
/// and model values as the diagnosis read them.
fn lab_tests(out: &Path, dir: &Path, model_ut: &Value, diagnosis: &Value) -> Section {
    let mut s = Section::new("lab-tests", "7b. The lab's tests against the calibrated model");
    let experiments = match crate::experiments::load(dir) {
        Ok(e) => e,
        Err(e) => {
            s.callout(format!("The experiments in {} no longer load: {e}", dir.display()));
            return s;
        }
    };
    s.paragraph(format!(
        "{} tests from {}{}. Calibration tests set the targets; held-out tests entered no fit.",
        experiments.tests.len(),
        dir.display(),
        if experiments.description.is_empty() { String::new() } else { format!(" ({})", experiments.description) }
    ));
    for t in &experiments.tests {
        s.figure(
            svg(out, &[plan::DIAGNOSIS, "diagnosis", &format!("curves_{}.svg", t.name)]),
            &format!("{} ({}, {}): lab specimens and the calibrated model", t.name, t.entry.test, t.entry.role),
        );
        match crate::reduction::lab::reduce(t) {
            Ok(r) => {
                let model = |k: &str| if t.entry.test == "ut" { model_ut["properties"][k].as_f64() } else { None };
                let rows = r
                    .summary
                    .iter()
                    .map(|(k, v)| {
                        vec![
                            k.clone(),
                            format!("{:.4} ± {:.4} ({}/{})", v.mean, v.std_dev, v.specimens, v.of),
                            num(model(k), 4),
                            diff(model(k), v.mean),
                        ]
                    })
                    .collect();
                s.table(
                    &format!(
                        "{}: reduced lab properties and the calibrated model's (UT at the model's own specimen)",
                        t.name
                    ),
                    &["property", "lab, mean ± sd", "model", "model against lab"],
                    rows,
                );
                let notes: Vec<&String> = r.specimens.iter().flat_map(|sp| &sp.notes).collect();
                if let Some(first) = notes.first() {
                    s.callout(format!("{}: {first}", t.name));
                }
            }
            Err(e) => {
                s.callout(format!("{}: not reduced: {}", t.name, e.message));
            }
        }
        let rows: Vec<Vec<String>> = diagnosis["gaps"]
            .as_array()
            .map(|g| g.as_slice())
            .unwrap_or_default()
            .iter()
            .filter(|g| g["test"].as_str() == Some(t.name.as_str()))
            .map(|g| {
                vec![
                    g["phase"].as_str().unwrap_or("?").to_string(),
                    g["unit"].as_str().unwrap_or("").to_string(),
                    num(g["experiment"]["mean"].as_f64(), 4),
                    num(g["model"]["mean"].as_f64(), 4),
                    num(g["z"].as_f64(), 2),
                ]
            })
            .collect();
        if !rows.is_empty() {
            s.table(
                &format!("{}: phases of the curve, lab against the calibrated model (SI units)", t.name),
                &["phase", "unit", "lab mean", "model mean", "z (gap in scatters)"],
                rows,
            );
        }
    }
    s
}

/// What the stages wrote that more than one section reads.
struct Outputs {
    bulk_campaign: Option<Csv>,
    bulk_calibration: Value,
    interlaminar_calibration: Value,
    thickness: Value,
    diagnosis: Value,
    /// The final parameter file, the interlaminar calibration's.
    calibrated_parameters: Option<toml::Value>,
}

impl Outputs {
    fn read(out: &Path) -> Outputs {
        Outputs {
            bulk_campaign: Csv::read(&out.join(plan::BULK_CAMPAIGN).join("campaign").join("dataset.csv")),
            bulk_calibration: json(out, &[plan::BULK_CALIBRATION, "calibration", "calibration.json"])
                .unwrap_or(Value::Null),
            interlaminar_calibration: json(out, &[plan::INTERLAMINAR_CALIBRATION, "calibration", "calibration.json"])
                .unwrap_or(Value::Null),
            thickness: json(out, &[plan::THICKNESS, "study", "thickness.json"]).unwrap_or(Value::Null),
            diagnosis: json(out, &[plan::DIAGNOSIS, "diagnosis", "diagnosis.json"]).unwrap_or(Value::Null),
            calibrated_parameters: text(out, &[plan::INTERLAMINAR_CALIBRATION, "calibration", "params.toml"])
                .and_then(|t| toml::from_str::<toml::Value>(&t).ok()),
        }
    }

    /// The range of a column of the bulk campaign's data set.
    fn bulk_range(&self, k: &str) -> Option<(f64, f64)> {
        self.bulk_campaign.as_ref().and_then(|c| c.column(k)).and_then(|v| range_of(&v))
    }

    /// A parameter of the final calibrated set, whichever section of the file holds it.
    fn param(&self, key: &str) -> Option<f64> {
        let p = self.calibrated_parameters.as_ref()?;
        p.as_table()?.values().find_map(|section| section.get(key)).and_then(|v| v.as_float())
    }

    /// The thickness study's points, thinnest first.
    fn thickness_points(&self) -> Vec<Value> {
        self.thickness["points"].as_array().cloned().unwrap_or_default()
    }
}

/// The result.json of validation run `run`.
fn validation_run(out: &Path, run: &str) -> Value {
    json(out, &[plan::VALIDATION, run, "result.json"]).unwrap_or(Value::Null)
}

/// The report's sections, built from the run's files.
pub fn build(out: &Path, settings: &Settings) -> Document {
    let budget = Budget::of(settings);
    let o = Outputs::read(out);
    let mut sections = vec![
        summary(out, settings, &budget, &o),
        bulk_campaign(out, settings, &o),
        bulk_models(out, &budget),
        sensitivity(out),
        bulk_calibration(out, &o),
        interlaminar(out, &o),
        validation(out, &budget),
        thickness(out, &budget, &o),
    ];
    if let Some(dir) = &settings.experiments {
        sections.push(lab_tests(out, dir, &validation_run(out, "ut"), &o.diagnosis));
    }
    sections.push(diagnosis(out, settings, &budget, &o.diagnosis));
    sections.push(how_to_reproduce(out, settings));

    Document {
        title: match &settings.experiments {
            Some(dir) => {
                format!("gepdem: DE–GEP calibration to the lab curves in {} (the method of Wang et al.)", dir.display())
            }
            None => "gepdem: DE–GEP calibration of Teroson MS 9399 (Wang et al.)".into(),
        },
        subtitle: format!("engine {} · {} · gepdem {}", settings.engine, budget.label, env!("CARGO_PKG_VERSION")),
        sections,
    }
}

/// The paper's numbers beside ours, why they differ, the verdict and the stages' times.
fn summary(out: &Path, settings: &Settings, budget: &Budget, o: &Outputs) -> Section {
    let (bulk_cal, inter_cal, thickness, diagnosis) =
        (&o.bulk_calibration, &o.interlaminar_calibration, &o.thickness, &o.diagnosis);
    let slj_thickness = json(out, &[plan::THICKNESS, "study", "slj_thickness.json"]).unwrap_or(Value::Null);
    let param = |key: &str| o.param(key);
    let bulk_range = |k: &str| o.bulk_range(k);
    let validation = |run: &str| validation_run(out, run);
    let mut summary = Section::new("summary", "Paper against gepdem");
    summary.paragraph(format!(
        "Engine: {}. Budget: {}. {}",
        settings.engine,
        budget.label,
        match &settings.experiments {
            Some(d) => format!("Targets and diagnosis from the user's experiments in {}.", d.display()),
            None =>
                "Bulk targets: the properties the paper's calibrated Table 4 set produces in this model (the paper's \
                     UT data are confidential). Interlaminar targets: the measured Table 5 values (AL–AL)."
                    .into(),
        }
    ));
    if settings.quick {
        summary.callout(
            "Quick run: coarse packings, small campaigns and short joints. The figures show the method working, not the \
             paper's resolution; run without --quick for that.",
        );
    }
    summary.paragraph(
        "The paper's regressed formulas (Eqs. 5–9) belong to PFC's solver; ours come from gepdem's own soft-bond \
         solver, so ranges, trends and R² are compared, not coefficients.",
    );
    let mut rows = Vec::new();
    for (label, key, (lo, hi)) in [
        ("f_t range, Fig. 6 (MPa)", "tensile_strength_mpa", paper::FIG6_TENSILE_STRENGTH_MPA),
        ("ε_p range, Fig. 6", "peak_strain", paper::FIG6_PEAK_STRAIN),
        ("E_s range, Fig. 6 (MPa)", "secant_modulus_mpa", paper::FIG6_SECANT_MODULUS_MPA),
    ] {
        let ours = bulk_range(key);
        rows.push(vec![
            label.into(),
            format!("{lo} – {hi}"),
            ours.map_or("–".into(), |(a, b)| format!("{a:.2} – {b:.2}")),
            ours.map_or("–".into(), |(a, b)| {
                format!("low end {}, high end {}", diff(Some(a), lo), diff(Some(b), hi))
            }),
        ]);
    }
    for (label, target) in [
        ("R² validation, f_t (Fig. 7)", "tensile_strength_mpa"),
        ("R² validation, ε_p (Fig. 7)", "peak_strain"),
        ("R² validation, E_s (Fig. 7)", "secant_modulus_mpa"),
    ] {
        let (_, r2, _) = model_r2(out, plan::BULK_MODELS, target);
        rows.push(vec![
            label.into(),
            format!("≥ {}", paper::FIG7_MIN_R2),
            num(r2, 3),
            r2.map_or("–".into(), |r| format!("{:+.3}", r - paper::FIG7_MIN_R2)),
        ]);
    }
    // The final set is the interlaminar stage's; the bulk stage's value stands beside it where they differ.
    for (label, key, value) in paper::TABLE4 {
        let bulk_stage = bulk_cal["parameters"][key].as_f64();
        let ours = param(key).or(bulk_stage);
        let beside = match bulk_stage {
            Some(b) if ours.is_some_and(|o| (o - b).abs() > 1e-9 * b.abs().max(1.0)) => {
                format!(" (bulk stage {})", num(Some(b), 3))
            }
            _ => String::new(),
        };
        rows.push(vec![format!("Table 4: {label}"), format!("{value}"), num(ours, 3), diff(ours, value) + &beside]);
    }
    for (label, key, value) in [
        ("Table 5: G_IC, AL–AL (N/mm)", plan::FRACTURE_PROPERTIES[0], paper::TABLE5_AL_MODE_I_N_PER_MM),
        ("Table 5: G_IIC, AL–AL (N/mm)", plan::FRACTURE_PROPERTIES[1], paper::TABLE5_AL_MODE_II_N_PER_MM),
    ] {
        let ours = inter_cal["achieved"][key].as_f64();
        rows.push(vec![label.into(), format!("{value}"), num(ours, 3), diff(ours, value)]);
    }
    let points = o.thickness_points();
    let g_at = |t: f64, k: &str| {
        points
            .iter()
            .find(|p| (p["thickness_mm"].as_f64().unwrap_or(-1.0) - t).abs() < 1e-9)
            .and_then(|p| p[k].as_f64())
    };
    let g1 = plan::FRACTURE_PROPERTIES[0];
    let peak = points
        .iter()
        .filter_map(|p| Some((p["thickness_mm"].as_f64()?, p[g1].as_f64()?)))
        .fold(None, |best: Option<(f64, f64)>, p| if best.is_none_or(|b| p.1 > b.1) { Some(p) } else { best });
    rows.push(vec![
        "G_IC at 0.1 mm, Fig. 18a (N/mm)".into(),
        format!("{}", paper::PAPER_MODE_I[0].1),
        num(g_at(0.1, g1), 3),
        diff(g_at(0.1, g1), paper::PAPER_MODE_I[0].1),
    ]);
    rows.push(vec![
        "G_IC peak and where, Fig. 18a".into(),
        format!("{} N/mm near {} mm", paper::PAPER_MODE_I[1].1, paper::PAPER_MODE_I[1].0),
        peak.map_or("–".into(), |(t, g)| format!("{g:.3} N/mm at {t} mm")),
        peak.map_or("–".into(), |(_, g)| diff(Some(g), paper::PAPER_MODE_I[1].1)),
    ]);
    let rises = |k: &str| {
        thickness[k].as_bool().map_or("–".to_string(), |b| if b { "rises".into() } else { "does not rise".into() })
    };
    rows.push(vec![
        "G_IIC against thickness, Fig. 18b".into(),
        "rises up to 1.0 mm".into(),
        rises("mode_ii_rises_with_thickness"),
        String::new(),
    ]);
    let (lo, hi) = paper::PAPER_SLJ_PEAK_LOAD_N;
    let al_loads: Vec<f64> = slj_thickness["points"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .filter(|p| p["adherend_modulus_gpa"].as_f64() == Some(70.0))
        .filter(|p| p["thickness_mm"].as_f64().is_some_and(|t| t <= paper::PAPER_SLJ_FLAT_UP_TO_MM + 1e-9))
        .filter_map(|p| p["peak_load_n"].as_f64())
        .collect();
    let al_range = range_of(&al_loads);
    rows.push(vec![
        "SLJ peak load, AL, 0.1–0.9 mm, Fig. 19b (N)".into(),
        format!("{lo} – {hi}"),
        al_range.map_or("–".into(), |(a, b)| format!("{a:.0} – {b:.0}")),
        al_range
            .map_or("–".into(), |(a, b)| format!("low end {}, high end {}", diff(Some(a), lo), diff(Some(b), hi))),
    ]);
    let al_al = validation("slj_al_al")["properties"]["peak_load_n"].as_f64();
    rows.push(vec![
        "SLJ AL–AL peak load at 0.56 mm, Fig. 15 (N)".into(),
        format!("{lo} – {hi} (§4.4)"),
        num(al_al, 0),
        diff(al_al, lo),
    ]);
    summary.table(
        "Where the paper gives a number, ours stands beside it",
        &["quantity", "paper", "gepdem", "difference"],
        rows,
    );
    summary.paragraph(why_ours_differ(settings, &bulk_cal, &inter_cal, &param, al_al));
    if let Some(v) = diagnosis["verdict"].as_str() {
        summary.callout(format!("Gap diagnosis verdict: {v}. {}", diagnosis["summary"].as_str().unwrap_or("")));
    }
    summary.table(
        "Stages (wall time on this machine)",
        &["stage", "folder", "wall time (s)", "notes"],
        stage_times(out),
    );
    summary
}

/// Stage 1: the bulk campaign's box and its stress–strain cloud.
fn bulk_campaign(out: &Path, settings: &Settings, o: &Outputs) -> Section {
    let bulk = &o.bulk_campaign;
    let mut s = Section::new("bulk-campaign", "1. Bulk campaign (Fig. 6)");
    s.paragraph(format!(
        "{} Latin-hypercube samples, UT at the base model's geometry. The box: {}.",
        bulk.as_ref().map_or(0, |c| c.rows.len()),
        design_description(out, settings, "bulk", plan::BULK_CAMPAIGN)
    ));
    s.figure(
        svg(out, &[plan::REPORT, "stress_strain_cloud.svg"]),
        "Fig. 6: engineering stress–strain curves of the campaign",
    );
    s
}

/// Stage 2: the GEP models of the bulk properties and their fit.
fn bulk_models(out: &Path, budget: &Budget) -> Section {
    let mut s = Section::new("bulk-models", "2. GEP models of f_t, ε_p and E_s (Fig. 7)");
    let first = json(out, &[plan::BULK_MODELS, plan::BULK_PROPERTIES[0], "model.json"]);
    s.paragraph(format!(
        "GEP preset `{}` ({} generations per run). Rows: {}.",
        budget.gep_preset,
        budget.gep_generations,
        first.as_ref().and_then(|m| m["split"].as_str().map(str::to_string)).unwrap_or_else(|| "–".into())
    ));
    let mut rows = Vec::new();
    for target in plan::BULK_PROPERTIES {
        let (train, validation_r2, formula) = model_r2(out, plan::BULK_MODELS, target);
        rows.push(vec![target.into(), num(train, 3), num(validation_r2, 3), formula.unwrap_or_else(|| "–".into())]);
    }
    s.table(
        &format!("R² on the training and validation rows (paper: over {})", paper::FIG7_MIN_R2),
        &["property", "R² train", "R² validation", "formula"],
        rows,
    );
    for target in plan::BULK_PROPERTIES {
        s.figure(
            svg(out, &[plan::BULK_MODELS, target, "parity_validation.svg"]),
            &format!("Fig. 7: {target}, validation rows"),
        );
    }
    s
}

/// Stage 3: the bulk models' Sobol indices and one-at-a-time sweeps.
fn sensitivity(out: &Path) -> Section {
    let mut s = Section::new("sensitivity", "3. Sensitivity (Fig. 8)");
    let sens = json(out, &[plan::SENSITIVITY, "sensitivity", "sensitivity.json"]).unwrap_or(Value::Null);
    let mut rows = Vec::new();
    if let Some(props) = sens.as_object() {
        for (prop, v) in props {
            if let Some(params) = v["parameters"].as_object() {
                for (name, p) in params {
                    rows.push(vec![
                        prop.clone(),
                        name.clone(),
                        num(p["sobol_first"].as_f64(), 3),
                        num(p["sobol_total"].as_f64(), 3),
                        num(p["contribution_range"].as_f64(), 3),
                    ]);
                }
            }
        }
    }
    s.table(
        "Sobol indices of the SR models over the campaign's ranges",
        &["property", "parameter", "first order", "total", "one-at-a-time range"],
        rows,
    );
    for target in plan::BULK_PROPERTIES {
        s.figure(
            svg(out, &[plan::SENSITIVITY, "sensitivity", &format!("oat_{target}.svg")]),
            &format!("Fig. 8: {target}"),
        );
    }
    s
}

/// Stage 4: the bulk calibration's targets and parameters against Table 4.
fn bulk_calibration(out: &Path, o: &Outputs) -> Section {
    let bulk_cal = &o.bulk_calibration;
    let param = |key: &str| o.param(key);
    let mut s = Section::new("bulk-calibration", "4. Bulk calibration (Table 4, Fig. 9)");
    s.table(
        "Targets, SR prediction and the verifying DE run",
        &["property", "target", "SR prediction", "DE run", "DE against target"],
        calibration_table(&bulk_cal),
    );
    let rows = paper::TABLE4
        .iter()
        .map(|(label, key, value)| {
            let bulk_stage = bulk_cal["parameters"][key].as_f64();
            let last = param(key);
            vec![
                label.to_string(),
                format!("{value}"),
                bulk_stage.map_or("fixed".into(), |v| format!("{v:.3}")),
                num(last, 3),
                diff(last.or(bulk_stage), *value),
            ]
        })
        .collect();
    s.table(
        "Calibrated parameters against Table 4: the bulk stage, then the interlaminar stage (the final set)",
        &["parameter", "Table 4", "bulk stage", "after the interlaminar stage", "final against Table 4"],
        rows,
    );
    s.figure(svg(out, &[plan::VALIDATION, "ut", "stress_strain.svg"]), "Fig. 9: UT at the calibrated parameters");
    s
}

/// Stages 5–7: the interlaminar campaign, its models and the calibration on them.
fn interlaminar(out: &Path, o: &Outputs) -> Section {
    let inter_cal = &o.interlaminar_calibration;
    let mut s = Section::new("interlaminar", "5. Interlaminar calibration (Table 5, Figs. 11–12)");
    let inter = Csv::read(&out.join(plan::INTERLAMINAR_CAMPAIGN).join("campaign").join("dataset.csv"));
    let inter_range = |k: &str| inter.as_ref().and_then(|c| c.column(k)).and_then(|v| range_of(&v));
    s.table(
        "Fracture energies in the interlaminar data set (N/mm)",
        &["property", "paper's largest (Fig. 11)", "gepdem range"],
        vec![
            vec![
                "G_IC".into(),
                format!("{}", paper::FIG11_MAX_MODE_I_N_PER_MM),
                inter_range(plan::FRACTURE_PROPERTIES[0]).map_or("–".into(), |(a, b)| format!("{a:.2} – {b:.2}")),
            ],
            vec![
                "G_IIC".into(),
                format!("{}", paper::FIG11_MAX_MODE_II_N_PER_MM),
                inter_range(plan::FRACTURE_PROPERTIES[1]).map_or("–".into(), |(a, b)| format!("{a:.2} – {b:.2}")),
            ],
        ],
    );
    let mut rows = Vec::new();
    for target in plan::FRACTURE_PROPERTIES {
        let (train, validation_r2, formula) = model_r2(out, plan::INTERLAMINAR_MODELS, target);
        rows.push(vec![target.into(), num(train, 3), num(validation_r2, 3), formula.unwrap_or_else(|| "–".into())]);
    }
    s.table("GEP models of the fracture energies", &["property", "R² train", "R² validation", "formula"], rows);
    s.table(
        "Targets, SR prediction and the verifying DE run (interlaminar models, AL)",
        &["property", "target", "SR prediction", "DE run", "DE against target"],
        calibration_table(&inter_cal),
    );
    if let Some(notes) =
        json(out, &[plan::INTERLAMINAR_CALIBRATION, "stage.json"]).and_then(|r| r["notes"].as_array().cloned())
    {
        for n in notes.iter().filter_map(|n| n.as_str()) {
            s.callout(n.to_string());
        }
    }
    if let Some(p) = inter_cal["parameters"].as_object() {
        let rows = p.iter().map(|(k, v)| vec![k.clone(), num(v.as_f64(), 3)]).collect();
        s.table("Calibrated interlaminar parameters", &["parameter", "value"], rows);
    }
    s.figure(svg(out, &[plan::REPORT, "fracture_energy_normal.svg"]), "Fig. 11a: normal separation–fracture energy");
    s.figure(svg(out, &[plan::REPORT, "fracture_energy_shear.svg"]), "Fig. 11b: tangential separation–fracture energy");
    for target in plan::FRACTURE_PROPERTIES {
        s.figure(
            svg(out, &[plan::INTERLAMINAR_MODELS, target, "parity_validation.svg"]),
            &format!("Fig. 12: {target}, validation rows"),
        );
    }
    s
}

/// Stage 8: the validation runs at the calibrated parameters.
fn validation(out: &Path, budget: &Budget) -> Section {
    let validation = |run: &str| validation_run(out, run);
    let mut s = Section::new("validation", "6. Validation (Figs. 14, 15, 17)");
    s.paragraph(format!(
        "Joint geometry overrides: {}.",
        if budget.joints.is_empty() { "none".into() } else { budget.joints.join(", ") }
    ));
    let mut rows = Vec::new();
    for (run, test, _, label) in plan::VALIDATION_RUNS {
        let r = validation(run);
        let p = &r["properties"];
        let (quantity, value) = match test {
            "ut" => ("f_t (MPa)", p["tensile_strength_mpa"].as_f64()),
            "dcb" | "enf" => ("G, CBBM (N/mm)", p["fracture_energy_n_per_mm"].as_f64()),
            _ => ("interface bonds broken (share)", p["interface_failure_fraction"].as_f64()),
        };
        rows.push(vec![
            label.into(),
            num(p["peak_load_n"].as_f64(), 1),
            p["failure_mode"].as_str().unwrap_or("–").into(),
            format!("{quantity}: {}", num(value, 3)),
            r["particles"].as_u64().map_or("–".into(), |n| n.to_string()),
            num(r["timing"]["wall_time_s"].as_f64(), 1),
        ]);
    }
    s.table(
        "Validation runs at the calibrated parameters (loads at the specimens' width)",
        &["test", "peak load (N)", "failure mode", "property", "particles", "wall time (s)"],
        rows,
    );
    for (run, test, _, label) in plan::VALIDATION_RUNS {
        let file = match test {
            "ut" => continue,
            "dcb" => "load_opening.svg",
            "enf" => "load_deflection.svg",
            _ => "load_displacement.svg",
        };
        s.figure(svg(out, &[plan::VALIDATION, run, file]), label);
    }
    s
}

/// Stage 9: the adhesive-thickness study.
fn thickness(out: &Path, budget: &Budget, o: &Outputs) -> Section {
    let points = o.thickness_points();
    let mut s = Section::new("thickness", "7. Adhesive-thickness study (Figs. 18–19)");
    let rows = points
        .iter()
        .map(|p| {
            vec![
                num(p["thickness_mm"].as_f64(), 2),
                num(p[plan::FRACTURE_PROPERTIES[0]].as_f64(), 3),
                num(p[plan::FRACTURE_PROPERTIES[1]].as_f64(), 3),
            ]
        })
        .collect();
    s.table("Fracture energies against adhesive thickness", &["thickness (mm)", "G_IC (N/mm)", "G_IIC (N/mm)"], rows);
    s.figure(
        svg(out, &[plan::THICKNESS, "study", "fracture_energy_vs_thickness.svg"]),
        "Fig. 18: fracture energies against thickness",
    );
    s.figure(
        svg(out, &[plan::THICKNESS, "study", "slj_peak_load_vs_thickness.svg"]),
        "Fig. 19: SLJ peak load against thickness",
    );
    for e in &budget.slj_moduli_gpa {
        s.figure(
            svg(out, &[plan::THICKNESS, "study", &format!("slj_load_displacement_e{e}gpa.svg")]),
            &format!("Fig. 19: SLJ load–displacement, adherend E = {e} GPa"),
        );
    }
    s
}

/// Stage 10: the gap diagnosis, its verdict and candidate effects.
fn diagnosis(out: &Path, settings: &Settings, budget: &Budget, diagnosis: &Value) -> Section {
    let mut s = Section::new("diagnosis", "8. Gap diagnosis");
    if settings.experiments.is_none() {
        s.callout(format!(
            "No lab curves were given, so the diagnosis runs on synthetic experiments: the calibrated model with an \
             effect switched on ({}: {}), a new packing per specimen and 1 % noise. The diagnosis is not told \
             which; the truth is in {}/experiments/truth.json, which it never reads.",
            budget.withheld_effect,
            budget.withheld_because,
            plan::DIAGNOSIS
        ));
    }
    s.paragraph(format!("Verdict: {}.", diagnosis["verdict"].as_str().unwrap_or("not run")));
    if let Some(truth) = json(out, &[plan::DIAGNOSIS, "experiments", "truth.json"]) {
        let withheld: Vec<String> = truth["effects"]
            .as_array()
            .cloned()
            .unwrap_or_default()
            .iter()
            .map(|e| {
                format!(
                    "{} ({} = {})",
                    e["effect"].as_str().unwrap_or("?"),
                    e["parameter"].as_str().unwrap_or("?"),
                    e["value"]
                )
            })
            .collect();
        let top = &diagnosis["ranking"][0];
        let found = top["parameters"]
            .as_object()
            .map(|p| p.iter().map(|(k, v)| format!("{k} = {}", num(v.as_f64(), 3))).collect::<Vec<_>>().join(", "))
            .unwrap_or_default();
        s.callout(format!(
            "Withheld: {}. Found: {} ({found}).",
            if withheld.is_empty() { "nothing".into() } else { withheld.join(", ") },
            diagnosis["verdict"].as_str().unwrap_or("not run")
        ));
    }
    if let Some(t) = diagnosis["summary"].as_str() {
        s.paragraph(t.to_string());
    }
    if let Some(t) = diagnosis["location"]["summary"].as_str() {
        s.paragraph(format!("Where: {t}."));
    }
    let rows = diagnosis["ranking"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .map(|r| {
            let params = r["parameters"]
                .as_object()
                .map(|p| p.iter().map(|(k, v)| format!("{k} = {}", num(v.as_f64(), 3))).collect::<Vec<_>>().join(", "))
                .unwrap_or_default();
            let pct = |v: Option<f64>| v.map_or("–".into(), |v| format!("{:.0} %", 100.0 * v));
            let interval = r["parameter_interval"]
                .as_object()
                .map(|p| {
                    p.iter()
                        .map(|(k, i)| format!("{k}: {} – {}", num(i[0].as_f64(), 3), num(i[1].as_f64(), 3)))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_else(|| "–".into());
            vec![
                r["effect"].as_str().unwrap_or("–").into(),
                params,
                interval,
                format!("{} ± {}", pct(r["gap_closed_fraction"].as_f64()), pct(r["uncertainty"].as_f64())),
                format!(
                    "{} ± {}",
                    pct(r["held_out_gap_closed_fraction"].as_f64()),
                    pct(r["held_out_uncertainty"].as_f64())
                ),
            ]
        })
        .collect();
    s.table(
        "Candidate effects, best first",
        &[
            "effect",
            "fitted parameters",
            "values the fitting tests cannot tell apart",
            "gap closed (all significant gaps)",
            "held-out gap closed",
        ],
        rows,
    );
    s.figure(svg(out, &[plan::DIAGNOSIS, "diagnosis", "gap_map.svg"]), "Gap over tests × curve phases, in scatters");
    if let Some(v) = diagnosis["verdict"].as_str().filter(|v| *v != "none") {
        s.figure(
            svg(out, &[plan::DIAGNOSIS, "diagnosis", &format!("gap_map_with_{v}.svg")]),
            &format!("The same gap map with {v} added"),
        );
    }
    let tests: Vec<String> = diagnosis["gaps"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .filter_map(|g| g["test"].as_str().map(String::from))
        .fold(Vec::new(), |mut v, t| {
            if !v.contains(&t) {
                v.push(t);
            }
            v
        });
    for t in tests {
        s.figure(
            svg(out, &[plan::DIAGNOSIS, "diagnosis", &format!("curves_{t}.svg")]),
            &format!("{t}: experiment band, base model and the model with the effect"),
        );
    }
    s
}

/// The command line that made this report, and where its outputs are.
fn how_to_reproduce(out: &Path, settings: &Settings) -> Section {
    let mut s = Section::new("reproduce", "9. How to reproduce");
    let mut command = String::from("gepdem reproduce");
    if settings.quick {
        command.push_str(" --quick");
    }
    command.push_str(&format!(" --engine {}", settings.engine));
    for (flag, value) in [
        ("--experiments", &settings.experiments),
        ("--params", &settings.params),
        ("--design-file", &settings.design_file),
    ] {
        if let Some(v) = value {
            command.push_str(&format!(" {flag} {}", v.display()));
        }
    }
    command.push_str(&format!(" --out {}", out.display()));
    s.code(command);
    s.paragraph(
        "Every stage folder holds the commands' logs (logs/) and outputs; rerunning the command resumes at the \
         first unfinished stage. The calibrated parameter file is 07_interlaminar_calibration/calibration/params.toml.",
    );
    s
}

/// Draws the missing figures, builds the report and writes OUT/report.html.
pub fn write(out: &Path, settings: &Settings) -> anyhow::Result<()> {
    draw_clouds(out)?;
    let doc = build(out, settings);
    output::write_atomic(&out.join("report.html"), html::render(&doc).as_bytes())
}
