//! `gepdem diagnose`: runs the gap diagnosis of `gepdem::diagnosis` on an
//! experiments folder. Every simulation it needs is kept in the run store
//! OUT/runs/ as it finishes (`gepdem::runs`: keyed by test, engine,
//! parameters, effects, seed and build), so an interrupted diagnosis resumes
//! without redoing them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde_json::json;

use gepdem::config;
use gepdem::diagnosis::{self, phases::PHASES, Case, Diagnosis, ModelCurve, Runner, Settings};
use gepdem::effects::EffectSet;
use gepdem::engine::{EngineOptions, Frame};
use gepdem::experiments::{self, Experiments};
use gepdem::output::{self, plot};
use gepdem::runs::{RunKey, RunStore};
use gepdem::virtual_tests::{self, TestContext};

use crate::commands::Failure;

#[derive(clap::Args)]
pub struct DiagnoseArgs {
    /// The experiments folder (manifest.toml and curves, docs/experiments.md).
    #[arg(long)]
    pub experiments: PathBuf,
    /// The calibrated model (a parameter file); default: EXPERIMENTS/model.toml.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long, default_value = "native")]
    pub engine: String,
    /// Packing seeds of the model, comma-separated: its own scatter.
    #[arg(long, default_value = "1,2,3")]
    pub seeds: String,
    /// A gap counts when it exceeds this many combined scatters.
    #[arg(long, default_value_t = 2.0)]
    pub significance: f64,
    /// Effects taken from screening to confirmation.
    #[arg(long, default_value_t = 2)]
    pub candidates: usize,
    /// Judge each effect on the model as given, without recalibrating it on
    /// the calibration tests (right only for a model that was not calibrated
    /// on data carrying the effect, e.g. a `twin --exact-model`).
    #[arg(long)]
    pub no_recalibration: bool,
    /// Parallel runs (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs virtual tests on one engine, one thread each, through the run store.
struct CachedRunner {
    engine: String,
    runs: RunStore,
    started: std::time::Instant,
    done: Mutex<usize>,
    /// Per case: the longest a simulated (not kept) run of it took, in seconds.
    seconds: Mutex<BTreeMap<String, f64>>,
}

impl CachedRunner {
    fn options(&self) -> EngineOptions {
        EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None }
    }
}

impl Runner for CachedRunner {
    fn run(&self, case: &Case, effects: &EffectSet, seed: u64) -> anyhow::Result<ModelCurve> {
        let key = RunKey::new(&case.test, &self.engine, &case.parameters, effects, seed);
        let kept = self.runs.get_or_run(&case.name, &key, || {
            let outcome = virtual_tests::run_with_effects(
                &case.test,
                &self.engine,
                &self.options(),
                &case.parameters,
                seed,
                effects,
            )?;
            diagnosis::model_curve(&outcome, case.x_quantity, case.y_quantity)
        })?;
        if kept.fresh {
            let mut seconds = self.seconds.lock().expect("run times lock");
            let longest = seconds.entry(case.name.clone()).or_insert(0.0);
            *longest = longest.max(kept.wall_s);
            drop(seconds);
            let mut done = self.done.lock().expect("progress lock");
            *done += 1;
            eprintln!(
                "  [{:>6.0} s] run {:>3}: {} effects {} seed {seed}",
                self.started.elapsed().as_secs_f64(),
                *done,
                case.name,
                effects.describe()
            );
        }
        Ok(kept.value)
    }

    fn frames(&self, case: &Case, seed: u64) -> anyhow::Result<(ModelCurve, Vec<Frame>, BTreeMap<String, Vec<u32>>)> {
        let mut engine = gepdem::engine::create(&self.engine, &self.options())?;
        let test = virtual_tests::create(&case.test)?;
        let frames = Mutex::new(Vec::new());
        let mut on_frame = |f: &Frame| {
            frames.lock().expect("frames lock").push(f.clone());
            Ok(())
        };
        let on_progress = |_| {};
        let none = EffectSet::none();
        let mut ctx = TestContext {
            parameters: &case.parameters,
            seed,
            effects: &none,
            frames: Some(60),
            on_frame: &mut on_frame,
            on_progress: &on_progress,
        };
        let outcome = test.run(engine.as_mut(), &mut ctx)?;
        let curve = diagnosis::model_curve(&outcome, case.x_quantity, case.y_quantity)?;
        let groups = virtual_tests::scene_groups(&case.test, &case.parameters, seed)?;
        Ok((curve, frames.into_inner().expect("frames lock"), groups))
    }

    /// The longest run of the case so far, in seconds; until one has run, its
    /// test's cost in UT runs. The first batch runs every case and is ordered
    /// by those estimates alone, every later one by measured times.
    fn cost_hint(&self, case: &Case) -> f64 {
        let seconds = self.seconds.lock().expect("run times lock").get(&case.name).copied();
        seconds.unwrap_or_else(|| virtual_tests::relative_cost(&case.test))
    }

    fn progress(&self, message: &str) {
        eprintln!("[{:>6.0} s] {message}", self.started.elapsed().as_secs_f64());
    }

    fn keeps_runs(&self) -> bool {
        true
    }
}

/// Every manifest test as a case: the model with the test's overrides, and
/// the phases of each specimen.
fn cases(experiments: &Experiments, model: &Path) -> Result<Vec<Case>, Failure> {
    let calibrated = config::load(Some(model), &[])
        .map_err(|e| Failure::Input(anyhow::anyhow!("{}: {e}", model.display())))?
        .parameters
        .with_calibration_rate_fixed();
    experiments
        .tests
        .iter()
        .map(|t| {
            let parameters = config::apply(&calibrated, &t.entry.model_overrides()).map_err(|e| {
                Failure::Input(anyhow::anyhow!(
                    "{} [tests.{}] applied to {}: {e}",
                    experiments::MANIFEST,
                    t.name,
                    model.display()
                ))
            })?;
            let experiment = t
                .curves
                .iter()
                .map(|c| {
                    diagnosis::phases::measure(&c.x, &c.y).ok_or_else(|| {
                        Failure::Input(anyhow::anyhow!(
                            "{}: the curve has no rising branch to measure phases on",
                            c.file.display()
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            let specimens: Vec<(&[f64], &[f64])> = t.curves.iter().map(|c| (&c.x[..], &c.y[..])).collect();
            let x_limit = diagnosis::comparable_extent(&specimens);
            let experiment = match x_limit {
                None => experiment,
                Some(_) => t
                    .curves
                    .iter()
                    .filter_map(|c| {
                        let n = diagnosis::points_up_to(&c.x, x_limit);
                        diagnosis::phases::measure(&c.x[..n], &c.y[..n])
                    })
                    .collect(),
            };
            Ok(Case {
                x_limit,
                name: t.name.clone(),
                test: t.entry.test.clone(),
                role: t.entry.role,
                parameters,
                x_quantity: t.curves[0].x_quantity,
                y_quantity: t.curves[0].y_quantity,
                experiment,
            })
        })
        .collect()
}

pub fn run(args: DiagnoseArgs) -> Result<(), Failure> {
    let input = Failure::Input;
    let experiments = experiments::load(&args.experiments).map_err(|e| input(e.into()))?;
    let model = args.model.clone().unwrap_or_else(|| args.experiments.join("model.toml"));
    if !model.exists() {
        return Err(input(anyhow::anyhow!(
            "no --model given and {} does not exist: give the calibrated model's parameter file",
            model.display()
        )));
    }
    let seeds = crate::commands::parse_seeds("--seeds", &args.seeds)?;
    if !(args.significance > 0.0) {
        return Err(input(anyhow::anyhow!("--significance must be > 0")));
    }
    gepdem::engine::create(&args.engine, &EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None })
        .map_err(input)?;
    let cases = cases(&experiments, &model)?;
    let runner = CachedRunner {
        engine: args.engine.clone(),
        runs: RunStore::open(&args.out.join("runs")).map_err(input)?,
        started: std::time::Instant::now(),
        done: Mutex::new(0),
        seconds: Mutex::new(BTreeMap::new()),
    };
    let settings = Settings {
        seeds,
        significance: args.significance,
        candidates: args.candidates,
        recalibrate: !args.no_recalibration,
        ..Settings::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Failure::Run(e.into()))?;
    let d = pool.install(|| diagnosis::diagnose(&cases, &runner, &settings)).map_err(Failure::Run)?;
    let wall = runner.started.elapsed().as_secs_f64();
    write_outputs(&args, &experiments, &cases, &d, &model, wall).map_err(Failure::Run)?;
    println!("{}", d.summary);
    if let Some(l) = &d.location {
        println!("where: {}", l.summary);
    }
    println!("diagnosis written to {} ({wall:.0} s)", args.out.join("diagnosis.json").display());
    Ok(())
}

fn write_outputs(
    args: &DiagnoseArgs,
    experiments: &Experiments,
    cases: &[Case],
    d: &Diagnosis,
    model: &Path,
    wall: f64,
) -> anyhow::Result<()> {
    let record = json!({
        "experiments": args.experiments,
        "model": model,
        "engine": args.engine,
        "wall_time_s": wall,
        "verdict": d.verdict,
        "summary": d.summary,
        "gaps": d.gaps,
        "ranking": d.ranking,
        "rejected_pair": d.rejected_pair,
        "screening": d.screening,
        "location": d.location,
        "seeds": d.seeds,
        "significance": d.significance,
    });
    output::write_json(&args.out.join("diagnosis.json"), &record)?;
    // The gap map: tests × phases, in scatters.
    let rows: Vec<String> = cases.iter().map(|c| format!("{} ({})", c.name, c.role)).collect();
    let cols: Vec<String> = PHASES.iter().map(|p| p.words().to_string()).collect();
    let z = |gaps: &[gepdem::diagnosis::gaps::PhaseGap]| -> Vec<Vec<Option<f64>>> {
        cases
            .iter()
            .map(|c| {
                PHASES
                    .iter()
                    .map(|&p| gaps.iter().find(|g| g.test == c.name && g.phase == p).and_then(|g| g.z))
                    .collect()
            })
            .collect()
    };
    plot::heat_map_svg(
        &args.out.join("gap_map.svg"),
        "Gap between experiment and model, in combined scatters (experiment − model)",
        &rows,
        &cols,
        &z(&d.gaps),
    )?;
    if let Some(top) = d.ranking.first() {
        plot::heat_map_svg(
            &args.out.join(format!("gap_map_with_{}.svg", top.effect)),
            &format!("Gap with {} switched on, in combined scatters", top.effect),
            &rows,
            &cols,
            &z(&top.gaps_after),
        )?;
    }
    // Per test: experiment band, base model, model with the top effect.
    for (k, (c, t)) in cases.iter().zip(&experiments.tests).enumerate() {
        let Some(band) = experiments::band(&t.curves, 120) else { continue };
        let (xs, ys) = (axis_scale(c.x_quantity), axis_scale(c.y_quantity));
        let scale = |curve: &ModelCurve| curve.x.iter().zip(&curve.y).map(|(a, b)| (a * xs.0, b * ys.0)).collect();
        let mut series = vec![plot::Series { label: "base model".into(), points: scale(&d.base_curves[k]) }];
        if let Some(top) = d.ranking.first() {
            series.push(plot::Series { label: format!("with {}", top.effect), points: scale(&top.curves_after[k]) });
        }
        plot::band_plot_svg(
            &args.out.join(format!("curves_{}.svg", c.name)),
            &format!("{} ({}): experiment band against the model", c.name, c.role),
            &format!("{} ({})", xs.1, xs.2),
            &format!("{} ({})", ys.1, ys.2),
            &band.x.iter().map(|v| v * xs.0).collect::<Vec<_>>(),
            &band.min.iter().map(|v| v * ys.0).collect::<Vec<_>>(),
            &band.max.iter().map(|v| v * ys.0).collect::<Vec<_>>(),
            &band.mean.iter().map(|v| v * ys.0).collect::<Vec<_>>(),
            series,
        )?;
    }
    if let Some(frame) = &d.location_frame {
        let mut w = output::vtk::FrameWriter::new(&args.out.join("where"))?;
        w.write(frame)?;
    }
    Ok(())
}

/// Plot units: factor from SI, axis name, unit.
fn axis_scale(q: experiments::Quantity) -> (f64, &'static str, &'static str) {
    match q {
        experiments::Quantity::Strain => (1.0, "strain", "-"),
        experiments::Quantity::Displacement => (1e3, "displacement", "mm"),
        experiments::Quantity::Stress => (1e-6, "stress", "MPa"),
        experiments::Quantity::Load => (1.0, "load", "N"),
        experiments::Quantity::LoadPerWidth => (1e-3, "load per width", "N/mm"),
    }
}
