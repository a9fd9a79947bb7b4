//! `gepdem twin`: synthetic experiments with withheld effects. Writes the
//! experiment folder (manifest.toml and one CSV per specimen), the base model
//! it started from as model.toml, and the truth, kept apart in truth.json.

use std::path::PathBuf;

use anyhow::Context;
use rayon::prelude::*;
use serde_json::json;

use gepdem::diagnosis::twin;
use gepdem::effects::EffectSet;
use gepdem::engine::EngineOptions;
use gepdem::output;
use gepdem::{config, virtual_tests};

use crate::Failure;

#[derive(clap::Args)]
pub struct TwinArgs {
    /// Effects to switch on, NAME=VALUE[,NAME=VALUE]; empty for a null twin (`gepdem effects` lists them).
    #[arg(long, default_value = "")]
    pub effects: String,
    /// Tests to make, comma-separated virtual tests; a joint may name its
    /// adherends, e.g. slj@aluminium:ppa.
    #[arg(long, default_value = "ut,dcb,slj,enf")]
    pub tests: String,
    /// Tests (of --tests) to mark held out; the others are calibration tests.
    #[arg(long, default_value = "")]
    pub held_out: String,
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

/// One test of the twin: manifest name, virtual test, adherends.
struct TwinTest {
    name: String,
    test: String,
    adherends: Vec<String>,
}

fn parse_tests(list: &str) -> Result<Vec<TwinTest>, Failure> {
    let known = virtual_tests::names();
    let mut tests: Vec<TwinTest> = vec![];
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (test, adherends) = match item.split_once('@') {
            Some((t, a)) => (t, a.split(':').map(str::to_string).collect::<Vec<_>>()),
            None => (item, vec![]),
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
        if tests.iter().any(|t| t.name == name) {
            return Err(Failure::Input(anyhow::anyhow!("--tests: `{item}` is given twice")));
        }
        tests.push(TwinTest { name, test: test.into(), adherends });
    }
    if tests.is_empty() {
        return Err(Failure::Input(anyhow::anyhow!("--tests is empty")));
    }
    Ok(tests)
}

pub fn run(args: TwinArgs) -> Result<(), Failure> {
    let input = |e: anyhow::Error| Failure::Input(e);
    let effects = EffectSet::parse(&args.effects).map_err(|e| input(anyhow::anyhow!("--effects: {e}")))?;
    let tests = parse_tests(&args.tests)?;
    let held_out: Vec<&str> = args.held_out.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    for h in &held_out {
        if !tests.iter().any(|t| t.name == *h) {
            return Err(input(anyhow::anyhow!("--held-out {h}: not among --tests ({})", args.tests)));
        }
    }
    if tests.iter().all(|t| held_out.contains(&t.name.as_str())) {
        return Err(input(anyhow::anyhow!("--held-out holds out every test: keep at least one calibration test")));
    }
    if args.specimens == 0 || !(args.noise >= 0.0 && args.noise < 0.5) {
        return Err(input(anyhow::anyhow!("--specimens must be ≥ 1 and --noise in [0, 0.5)")));
    }
    let base = config::load(args.parameters.params.as_deref(), &args.parameters.set).map_err(|e| input(e.into()))?;
    gepdem::engine::create(&args.engine, &EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None })
        .map_err(input)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))
        .map_err(input)?;

    let jobs: Vec<(usize, usize)> = (0..tests.len()).flat_map(|t| (0..args.specimens).map(move |k| (t, k))).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Failure::Run(e.into()))?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<anyhow::Result<()>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(t, k)| {
                let test = &tests[t];
                let parameters = parameters_for(&base.parameters, test)?;
                let seed = twin::specimen_seed(args.seed, k);
                let file = args.out.join(format!("{}_{}.csv", test.name, k + 1));
                if !file.exists() {
                    let options = EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None };
                    let outcome = virtual_tests::run_with_effects(
                        &test.test,
                        &args.engine,
                        &options,
                        &parameters,
                        seed,
                        &effects,
                    )
                    .with_context(|| format!("{} specimen {}", test.name, k + 1))?;
                    let (xq, yq, xh, yh) = twin::quantities(&test.test);
                    let curve = gepdem::diagnosis::model_curve(&outcome, xq, yq)?;
                    let (x, y) = twin::noisy_specimen(&curve.x, &curve.y, args.noise, seed ^ 0x6e6f_6973_65);
                    let mut csv = format!("{xh},{yh}\n");
                    for (a, b) in x.iter().zip(&y) {
                        csv.push_str(&format!(
                            "{:.9e},{:.9e}\n",
                            twin::to_header_unit(xq, *a),
                            twin::to_header_unit(yq, *b)
                        ));
                    }
                    output::write_atomic(&file, csv.as_bytes())?;
                }
                let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                eprintln!("twin: {n}/{} specimens ({} {})", jobs.len(), test.name, k + 1);
                Ok(())
            })
            .collect()
    });
    for r in results {
        r.map_err(Failure::Run)?;
    }

    let mut manifest = String::from("description = \"synthetic twin experiments (gepdem twin)\"\n");
    for t in &tests {
        let parameters = parameters_for(&base.parameters, t).map_err(Failure::Run)?;
        let rate = if t.test == "ut" { parameters.ut.grip_speed_m_s } else { parameters.joint.load_speed_m_s };
        let role = if held_out.contains(&t.name.as_str()) { "held_out" } else { "calibration" };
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
    let model = toml::to_string(&base.parameters).map_err(|e| Failure::Run(e.into()))?;
    write("model.toml", format!("# The base model the twin started from (no effect).\n{model}").as_bytes())?;
    let truth = json!({
        "effects": effects.active.iter().map(|(e, v)| json!({ "effect": e.name(), "parameter": e.parameter().name, "unit": e.parameter().unit, "value": v })).collect::<Vec<_>>(),
        "verdict": effects.active.first().map_or("none", |(e, _)| e.name()),
        "tests": tests.iter().map(|t| t.name.clone()).collect::<Vec<_>>(),
        "held_out": held_out,
        "specimens": args.specimens,
        "noise": args.noise,
        "seed": args.seed,
        "engine": args.engine,
    });
    // The truth sits beside, not inside, the experiments: diagnose never reads it.
    write("truth.json", serde_json::to_string_pretty(&truth).map_err(|e| Failure::Run(e.into()))?.as_bytes())?;
    println!("twin written to {} ({} tests × {} specimens)", args.out.display(), tests.len(), args.specimens);
    Ok(())
}

/// The base parameters with a twin test's adherends.
fn parameters_for(base: &config::Parameters, t: &TwinTest) -> anyhow::Result<config::Parameters> {
    let mut p = base.clone();
    if let Some(bottom) = t.adherends.first() {
        p.joint.adherend = bottom.clone();
        p.joint.adherend_top = t.adherends.get(1).cloned().unwrap_or_default();
    }
    Ok(p)
}
