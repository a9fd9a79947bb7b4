//! `gepdem twin`: synthetic experiments with withheld effects. Writes the
//! experiment folder (manifest.toml and one CSV per specimen) and the truth,
//! kept apart in truth.json. As `model.toml` it writes what a lab would have:
//! the base model calibrated on the twin's own calibration tests, which
//! carry the effect (`--exact-model` writes the generating model instead).

use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;

use gepdem::calibration::{closed_loop, from_experiments};
use gepdem::diagnosis::twin;
use gepdem::effects::EffectSet;
use gepdem::engine::EngineOptions;
use gepdem::output;
use gepdem::runs::{RunKey, RunStore};
use gepdem::{config, virtual_tests};

use crate::commands::Failure;

#[derive(clap::Args)]
pub struct TwinArgs {
    /// Effects to switch on, NAME=VALUE[,NAME=VALUE]; empty for a null twin (`gepdem effects` lists them).
    #[arg(long, default_value = "")]
    pub effects: String,
    /// Tests to make, comma-separated virtual tests; a joint may name its
    /// adherends, e.g. slj@aluminium:ppa, and any test its nominal strain
    /// rate in 1/s, e.g. ut@0.05.
    #[arg(long, default_value = "ut,dcb,slj,enf")]
    pub tests: String,
    /// Every UT of --tests without a rate of its own is made at each of these
    /// nominal strain rates (1/s), named e.g. ut_0p05_per_s.
    #[arg(long, default_value = "")]
    pub rates: String,
    /// Tests (by name) to mark held out: they enter nothing before the diagnosis's verdict.
    #[arg(long, default_value = "")]
    pub held_out: String,
    /// Tests (by name) to mark validation: where the diagnosis looks for
    /// gaps; the model is not calibrated on them. The rest are calibration tests.
    #[arg(long, default_value = "")]
    pub validation: String,
    /// Write the generating model (without its effects) as model.toml instead
    /// of calibrating the base model on the calibration tests: for debugging.
    #[arg(long)]
    pub exact_model: bool,
    /// Packing seeds of the calibration's runs (the diagnosis's default seeds).
    #[arg(long, default_value = "1,2,3")]
    pub calibration_seeds: String,
    /// Specimens per test, each on its own packing.
    #[arg(long, default_value_t = 4)]
    pub specimens: usize,
    /// Measurement noise: standard deviation as a fraction of the peak load.
    #[arg(long, default_value_t = 0.01)]
    pub noise: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value = "native")]
    pub engine: String,
    #[command(flatten)]
    pub parameters: crate::commands::ParameterArgs,
    /// Parallel runs (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long)]
    pub out: PathBuf,
}

/// One test of the twin: manifest name, virtual test, adherends, rate.
struct TwinTest {
    name: String,
    test: String,
    adherends: Vec<String>,
    /// Nominal strain rate (1/s); `None` keeps the model's speed.
    rate_per_s: Option<f64>,
}

/// 0.05 → "0p05".
fn rate_label(rate: f64) -> String {
    format!("{rate}").replace('.', "p").replace('-', "m")
}

fn parse_rates(list: &str, flag: &str) -> Result<Vec<f64>, Failure> {
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|r| {
            r.parse::<f64>().ok().filter(|v| *v > 0.0 && v.is_finite()).ok_or_else(|| {
                Failure::Input(anyhow::anyhow!("{flag}: `{r}` is not a strain rate (a positive number in 1/s)"))
            })
        })
        .collect()
}

fn parse_tests(list: &str, rates: &[f64]) -> Result<Vec<TwinTest>, Failure> {
    let known = virtual_tests::names();
    let mut tests: Vec<TwinTest> = vec![];
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (test, qualifier) = match item.split_once('@') {
            Some((t, a)) => (t, Some(a)),
            None => (item, None),
        };
        let own_rate = qualifier.and_then(|q| q.parse::<f64>().ok());
        if own_rate.is_some_and(|r| !(r > 0.0 && r.is_finite())) {
            return Err(Failure::Input(anyhow::anyhow!("--tests {item}: the rate must be a positive number in 1/s")));
        }
        let adherends: Vec<String> = match (qualifier, own_rate) {
            (Some(a), None) => a.split(':').map(str::to_string).collect(),
            _ => vec![],
        };
        if !known.contains(&test) {
            return Err(Failure::Input(anyhow::anyhow!(
                "--tests: unknown virtual test `{test}`; available: {}",
                known.join(", ")
            )));
        }
        for a in &adherends {
            gepdem::adherend::material(a).map_err(|e| Failure::Input(anyhow::anyhow!("--tests {item}: {e}")))?;
        }
        let name = if adherends.is_empty() { test.to_string() } else { format!("{test}_{}", adherends.join("_")) };
        let at: Vec<Option<f64>> = match own_rate {
            Some(r) => vec![Some(r)],
            None if test == "ut" && !rates.is_empty() => rates.iter().map(|&r| Some(r)).collect(),
            None => vec![None],
        };
        for rate in at {
            let name = rate.map_or(name.clone(), |r| format!("{name}_{}_per_s", rate_label(r)));
            if tests.iter().any(|t| t.name == name) {
                return Err(Failure::Input(anyhow::anyhow!("--tests: `{item}` makes `{name}` twice")));
            }
            tests.push(TwinTest { name, test: test.into(), adherends: adherends.clone(), rate_per_s: rate });
        }
    }
    if tests.is_empty() {
        return Err(Failure::Input(anyhow::anyhow!("--tests is empty")));
    }
    Ok(tests)
}

pub fn run(args: TwinArgs) -> Result<(), Failure> {
    let input = |e: anyhow::Error| Failure::Input(e);
    let effects = EffectSet::parse(&args.effects).map_err(|e| input(anyhow::anyhow!("--effects: {e}")))?;
    let rates = parse_rates(&args.rates, "--rates")?;
    let tests = parse_tests(&args.tests, &rates)?;
    let names = |list: &str, flag: &str| -> Result<Vec<String>, Failure> {
        let named: Vec<String> = list.split(',').map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect();
        for h in &named {
            if !tests.iter().any(|t| t.name == *h) {
                let made: Vec<&str> = tests.iter().map(|t| t.name.as_str()).collect();
                return Err(input(anyhow::anyhow!("{flag} {h}: not among the tests made ({})", made.join(", "))));
            }
        }
        Ok(named)
    };
    let (held_out, validation) = (names(&args.held_out, "--held-out")?, names(&args.validation, "--validation")?);
    if let Some(both) = held_out.iter().find(|h| validation.contains(h)) {
        return Err(input(anyhow::anyhow!("`{both}` is given both --held-out and --validation")));
    }
    let role_of = |t: &TwinTest| {
        if held_out.contains(&t.name) {
            "held_out"
        } else if validation.contains(&t.name) {
            "validation"
        } else {
            "calibration"
        }
    };
    if tests.iter().all(|t| role_of(t) != "calibration") {
        return Err(input(anyhow::anyhow!(
            "--held-out and --validation take every test: keep at least one calibration test"
        )));
    }
    let calibration_seeds = crate::commands::parse_seeds("--calibration-seeds", &args.calibration_seeds)?;
    if args.specimens == 0 || !(args.noise >= 0.0 && args.noise < 0.5) {
        return Err(input(anyhow::anyhow!("--specimens must be ≥ 1 and --noise in [0, 0.5)")));
    }
    let mut base =
        config::load(args.parameters.params.as_deref(), &args.parameters.set).map_err(|e| input(e.into()))?;
    // The generating model's rate effects scale from its own UT rate, not from each test's.
    base.parameters = base.parameters.with_calibration_rate_fixed();
    gepdem::engine::create(&args.engine, &EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None })
        .map_err(input)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))
        .map_err(input)?;

    // Every run the twin makes is kept, specimens and calibration alike, beside
    // the experiments folder and not in it: the runs' keys name the effects.
    let runs = RunStore::open(&runs_dir(&args.out)).map_err(Failure::Run)?;
    let jobs: Vec<(usize, usize)> = (0..tests.len()).flat_map(|t| (0..args.specimens).map(move |k| (t, k))).collect();
    // The costliest tests first, so that a DCB does not run alone at the end.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    let cost = |j: usize| virtual_tests::relative_cost(&tests[jobs[j].0].test);
    order.sort_by(|&a, &b| cost(b).total_cmp(&cost(a)));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Failure::Run(e.into()))?;
    let workers = pool.current_num_threads();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = gepdem::runs::side_by_side(workers, &order, |j| -> anyhow::Result<()> {
        let (t, k) = jobs[j];
        let test = &tests[t];
        let parameters = parameters_for(&base.parameters, test)?;
        let seed = twin::specimen_seed(args.seed, k);
        let label = format!("{}_{}", test.name, k + 1);
        let key = RunKey::new(&test.test, &args.engine, &parameters, &effects, seed);
        let (xq, yq, xh, yh) = twin::quantities(&test.test);
        let curve = runs
            .get_or_run(&label, &key, || {
                let options = EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None };
                let outcome =
                    virtual_tests::run_with_effects(&test.test, &args.engine, &options, &parameters, seed, &effects)?;
                gepdem::diagnosis::model_curve(&outcome, xq, yq)
            })
            .with_context(|| format!("{} specimen {}", test.name, k + 1))?
            .value;
        // The noise is drawn from the seed, so a rewritten specimen is the same file.
        let (x, y) = twin::noisy_specimen(&curve.x, &curve.y, args.noise, seed ^ 0x6e6f_6973_65);
        let mut csv = format!("{xh},{yh}\n");
        for (a, b) in x.iter().zip(&y) {
            csv.push_str(&format!("{:.9e},{:.9e}\n", twin::to_header_unit(xq, *a), twin::to_header_unit(yq, *b)));
        }
        output::write_atomic(&args.out.join(format!("{label}.csv")), csv.as_bytes())?;
        let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        eprintln!("twin: {n}/{} specimens ({} {})", jobs.len(), test.name, k + 1);
        Ok(())
    });
    for r in results.into_iter().flatten() {
        r.map_err(Failure::Run)?;
    }

    let mut manifest = String::from("description = \"synthetic twin experiments (gepdem twin)\"\n");
    for t in &tests {
        let parameters = parameters_for(&base.parameters, t).map_err(Failure::Run)?;
        let rate = if t.test == "ut" { parameters.ut.grip_speed_m_s } else { parameters.joint.load_speed_m_s };
        let role = role_of(t);
        let (bottom, top) = parameters.joint.adherend_names();
        let adherends = if t.test == "ut" { String::new() } else { format!("adherends = [\"{bottom}\", \"{top}\"]\n") };
        let specimens: Vec<String> = (0..args.specimens).map(|k| format!("\"{}_{}.csv\"", t.name, k + 1)).collect();
        manifest.push_str(&format!(
            "\n[tests.{}]\ntest = \"{}\"\nrole = \"{role}\"\nloading_rate_m_s = {rate}\n{adherends}specimens = [{}]\n",
            t.name,
            t.test,
            specimens.join(", ")
        ));
    }
    let write = |name: &str, bytes: &[u8]| output::write_atomic(&args.out.join(name), bytes).map_err(Failure::Run);
    write(gepdem::experiments::MANIFEST, manifest.as_bytes())?;
    let generating = toml::to_string(&base.parameters).map_err(|e| Failure::Run(e.into()))?;
    let (model, calibration) = if args.exact_model {
        (format!("# The generating model, without its effects (gepdem twin --exact-model).\n{generating}"), None)
    } else {
        let experiments = gepdem::experiments::load(&args.out).map_err(|e| Failure::Run(e.into()))?;
        // The calibration's runs are kept too: an interrupted twin resumes its calibration.
        let run_test = |test: &str, p: &config::Parameters, seed: u64| {
            let key = RunKey::new(test, &args.engine, p, &EffectSet::none(), seed);
            let kept = runs.get_or_run(&format!("calibration_{test}"), &key, || {
                let options = EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None };
                Ok(virtual_tests::run_quietly(test, &args.engine, &options, p, seed)?.properties)
            })?;
            Ok(kept.value)
        };
        let settings = closed_loop::LoopSettings { tolerance: CALIBRATION_TOLERANCE, max_refinements: 12 };
        let progress = |m: &str| eprintln!("twin: {m}");
        let calibrated = pool
            .install(|| {
                from_experiments::calibrate(
                    &experiments,
                    &base.parameters,
                    &calibration_seeds,
                    &settings,
                    &run_test,
                    &progress,
                )
            })
            .map_err(Failure::Run)?;
        let text = toml::to_string(&calibrated.parameters).map_err(|e| Failure::Run(e.into()))?;
        let on: std::collections::BTreeSet<&str> =
            calibrated.stages.iter().flat_map(|s| s.targets.iter().map(|t| t.test.as_str())).collect();
        let values: Vec<String> = calibrated.values().iter().map(|(n, v)| format!("{n} = {v:.4}")).collect();
        let header = format!(
            "# Calibrated by gepdem twin on the calibration tests ({}), as a lab would calibrate:\n\
             # {}; worst miss {:.1} % after {} runs.\n",
            on.into_iter().collect::<Vec<_>>().join(", "),
            values.join(", "),
            100.0 * calibrated.worst_miss(),
            calibrated.runs()
        );
        if !calibrated.met() {
            eprintln!(
                "twin: the calibration misses its targets by up to {:.1} %; model.toml is its best run",
                100.0 * calibrated.worst_miss()
            );
        }
        (format!("{header}\n{text}"), Some(calibrated))
    };
    write("model.toml", model.as_bytes())?;
    let truth = json!({
        "effects": effects.active.iter().map(|(e, v)| json!({ "effect": e.name(), "parameter": e.parameter().name, "unit": e.parameter().unit, "value": v })).collect::<Vec<_>>(),
        "verdict": effects.active.first().map_or("none", |(e, _)| e.name()),
        "tests": tests.iter().map(|t| t.name.clone()).collect::<Vec<_>>(),
        "held_out": held_out,
        "specimens": args.specimens,
        "noise": args.noise,
        "seed": args.seed,
        "engine": args.engine,
        "roles": tests.iter().map(|t| (t.name.clone(), role_of(t))).collect::<std::collections::BTreeMap<_, _>>(),
        "generating_model": generating,
        "model": if args.exact_model { "the generating model" } else { "calibrated on the calibration tests" },
        "calibration": calibration,
    });
    // The truth sits beside, not inside, the experiments: diagnose never reads it.
    write("truth.json", serde_json::to_string_pretty(&truth).map_err(|e| Failure::Run(e.into()))?.as_bytes())?;
    println!("twin written to {} ({} tests × {} specimens)", args.out.display(), tests.len(), args.specimens);
    Ok(())
}

/// The base parameters with a twin test's adherends and rate.
fn parameters_for(base: &config::Parameters, t: &TwinTest) -> anyhow::Result<config::Parameters> {
    let mut p = base.clone();
    if let Some(bottom) = t.adherends.first() {
        p.joint.adherend = bottom.clone();
        p.joint.adherend_top = t.adherends.get(1).cloned().unwrap_or_default();
    }
    if let Some(rate) = t.rate_per_s {
        if t.test == "ut" {
            p.ut.grip_speed_m_s = rate * p.ut.length_mm * 1e-3;
        } else {
            p.joint.load_speed_m_s = rate * p.joint.adhesive_thickness_mm * 1e-3;
        }
    }
    Ok(p)
}

/// The twin's calibration aims at every target within this relative error
/// (or twice the seed scatter of the mean), as `calibrate --verify` does.
const CALIBRATION_TOLERANCE: f64 = 0.03;

/// Where a twin written to `out` keeps its runs: `OUT.runs` beside it.
fn runs_dir(out: &std::path::Path) -> PathBuf {
    let mut name = out.file_name().map(|n| n.to_os_string()).unwrap_or_else(|| "twin".into());
    name.push(".runs");
    out.with_file_name(name)
}
