//! `gepdem calibrate`: parameters whose SR predictions hit target properties
//! (sequential and global methods), optionally verified, and refined, by
//! running the DE model itself.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Deserialize;
use serde_json::json;

use gepdem::calibration::{self, closed_loop, Property, Solution, Space};
use gepdem::effects::EffectSet;
use gepdem::engine::EngineOptions;
use gepdem::models::{self, SavedModel};
use gepdem::runs::{RunKey, RunStore};
use gepdem::{config, output, sensitivity, virtual_tests};

use crate::commands::sensitivity::input_ranges;
use crate::commands::Failure;

/// The paper's order (§3.3): secant modulus first, then strength, then peak strain.
const PAPER_ORDER: [&str; 3] = ["secant_modulus_mpa", "tensile_strength_mpa", "peak_strain"];
/// Sobol base samples for ranking parameters in the sequential method.
const INFLUENCE_SAMPLES: usize = 4096;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetsFile {
    /// Virtual test that `--verify` runs.
    #[serde(default = "default_test")]
    test: String,
    targets: BTreeMap<String, f64>,
    /// Parameters held at these values.
    #[serde(default)]
    fixed: BTreeMap<String, f64>,
    /// Narrower search ranges, [min, max].
    #[serde(default)]
    ranges: BTreeMap<String, (f64, f64)>,
    /// Order of the sequential method (default: the paper's).
    #[serde(default)]
    order: Vec<String>,
}

fn default_test() -> String {
    "ut".into()
}

#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// TOML with [targets] (property = value) and optional [fixed], [ranges], order, test.
    #[arg(long)]
    pub targets: PathBuf,
    /// Directory of models written by `gepdem regress`.
    #[arg(long)]
    pub models: PathBuf,
    /// Run the DE model at the parameters found and refine if it misses.
    #[arg(long)]
    pub verify: bool,
    #[arg(long, default_value = "native")]
    pub engine: String,
    #[command(flatten)]
    pub parameters: crate::commands::ParameterArgs,
    /// Largest relative error accepted from the SR models and from the DE run.
    #[arg(long, default_value_t = 0.03)]
    pub tolerance: f64,
    /// DE-in-the-loop refinements after the first verification run.
    #[arg(long, default_value_t = 6)]
    pub max_refinements: usize,
    /// Packing seeds of the verification runs, comma-separated: every run is
    /// their mean, and a target counts as met within twice the scatter of that mean.
    #[arg(long, default_value = "1,2,3")]
    pub seeds: String,
    #[arg(long)]
    pub out: PathBuf,
}

fn input_error(e: impl std::fmt::Display) -> Failure {
    Failure::Input(anyhow::anyhow!("{e}"))
}

fn read_targets(path: &Path) -> Result<TargetsFile, Failure> {
    let text =
        std::fs::read_to_string(path).map_err(|e| input_error(format!("cannot read {}: {e}", path.display())))?;
    let t: TargetsFile =
        toml::from_str(&text).map_err(|e| input_error(format!("{}: {}", path.display(), e.to_string().trim_end())))?;
    if t.targets.is_empty() {
        return Err(input_error(format!("{}: [targets] is empty", path.display())));
    }
    for (k, v) in &t.targets {
        if !(v.is_finite() && *v != 0.0) {
            return Err(input_error(format!("{}: target `{k}` = {v}; it must be finite and non-zero", path.display())));
        }
    }
    Ok(t)
}

/// The search space: every input of the target models, with the ranges they
/// were fitted over (narrowed by [ranges]) and base values from the parameter set.
fn build_space(
    file: &TargetsFile,
    path: &Path,
    chosen: &[&SavedModel],
    base: &config::Parameters,
) -> Result<Space, Failure> {
    let mut names: Vec<String> = Vec::new();
    let mut ranges: Vec<(f64, f64)> = Vec::new();
    for m in chosen {
        let r = input_ranges(m).map_err(input_error)?;
        for (name, range) in m.inputs.iter().zip(r) {
            match names.iter().position(|n| n == name) {
                Some(i) => ranges[i] = (ranges[i].0.max(range.0), ranges[i].1.min(range.1)),
                None => {
                    names.push(name.clone());
                    ranges.push(range);
                }
            }
        }
    }
    for (k, &(lo, hi)) in &file.ranges {
        let i = names.iter().position(|n| n == k).ok_or_else(|| {
            input_error(format!(
                "{}: [ranges] names `{k}`, which no target model uses ({})",
                path.display(),
                names.join(", ")
            ))
        })?;
        if !(lo < hi) {
            return Err(input_error(format!("{}: [ranges] {k} = [{lo}, {hi}] needs min < max", path.display())));
        }
        ranges[i] = (lo, hi);
    }
    let mut base_values = Vec::new();
    for n in &names {
        base_values.push(config::numeric_value(base, n).ok_or_else(|| {
            input_error(format!("model input `{n}` is not a numeric parameter of the base parameter set"))
        })?);
    }
    let mut free = vec![true; names.len()];
    for (k, &v) in &file.fixed {
        let i = names.iter().position(|n| n == k).ok_or_else(|| {
            input_error(format!(
                "{}: [fixed] names `{k}`, which no target model uses ({})",
                path.display(),
                names.join(", ")
            ))
        })?;
        base_values[i] = v;
        free[i] = false;
    }
    for (i, v) in base_values.iter_mut().enumerate() {
        if free[i] {
            *v = v.clamp(ranges[i].0, ranges[i].1);
        }
    }
    let refinable = names.iter().map(|n| !config::PACKING_PARAMETERS.contains(&n.as_str())).collect();
    Ok(Space { names, ranges, base: base_values, free, refinable })
}

fn properties(file: &TargetsFile, chosen: &[&SavedModel], space: &Space) -> Vec<Property> {
    chosen
        .iter()
        .map(|m| {
            let index: Vec<usize> =
                m.inputs.iter().map(|i| space.names.iter().position(|n| n == i).expect("in the space")).collect();
            let tree = m.tree.clone();
            let ranges: Vec<(f64, f64)> = index.iter().map(|&i| space.ranges[i]).collect();
            let f = move |x: &[f64]| tree.evaluate(x);
            let influence_local = sensitivity::sobol(&f, &ranges, INFLUENCE_SAMPLES, 1).total;
            let mut influence = vec![0.0; space.names.len()];
            for (k, &i) in index.iter().enumerate() {
                influence[i] = influence_local[k];
            }
            let tree = m.tree.clone();
            Property {
                name: m.target.clone(),
                target: file.targets[&m.target],
                predict: Box::new(move |x: &[f64]| {
                    let local: Vec<f64> = index.iter().map(|&i| x[i]).collect();
                    tree.evaluate(&local)
                }),
                influence,
            }
        })
        .collect()
}

fn named(space: &Space, x: &[f64]) -> BTreeMap<String, f64> {
    space.names.iter().cloned().zip(x.iter().copied()).collect()
}

fn by_property(props: &[Property], values: &[f64]) -> BTreeMap<String, f64> {
    props.iter().map(|p| p.name.clone()).zip(values.iter().copied()).collect()
}

pub fn run(args: CalibrateArgs) -> Result<(), Failure> {
    let file = read_targets(&args.targets)?;
    let loaded = models::load_dir(&args.models).map_err(|e| Failure::Input(e.into()))?;
    let mut chosen: Vec<&SavedModel> = Vec::new();
    for target in file.targets.keys() {
        let (_, m) = loaded.get(target).ok_or_else(|| {
            input_error(format!(
                "{}: no model of target `{target}` in {}; models there: {}",
                args.targets.display(),
                args.models.display(),
                loaded.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })?;
        chosen.push(m);
    }
    let base = config::load(args.parameters.params.as_deref(), &args.parameters.set)
        .map_err(|e| Failure::Input(e.into()))?
        .parameters;
    let space = build_space(&file, &args.targets, &chosen, &base)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))
        .map_err(Failure::Run)?;

    let props = properties(&file, &chosen, &space);
    let order: Vec<String> = if file.order.is_empty() {
        let mut o: Vec<String> =
            PAPER_ORDER.iter().map(|s| s.to_string()).filter(|p| file.targets.contains_key(p)).collect();
        let rest: Vec<String> = file.targets.keys().filter(|k| !o.contains(k)).cloned().collect();
        o.extend(rest);
        o
    } else {
        file.order.clone()
    };
    let order_index: Vec<usize> = order
        .iter()
        .map(|p| {
            props.iter().position(|q| &q.name == p).ok_or_else(|| {
                input_error(format!("{}: order names `{p}`, which is not in [targets]", args.targets.display()))
            })
        })
        .collect::<Result<_, _>>()?;

    // Reachability first: a target outside what its model can produce within the ranges is named, never clipped.
    let reach: Vec<(f64, f64)> = props.iter().map(|p| calibration::reachable_range(&space, p, 3)).collect();
    let (sequential, stages) = calibration::sequential(&space, &props, &order_index);
    let global = calibration::global(&space, &props, Some(&sequential.parameters), 7);
    let best = if global.objective <= sequential.objective { global.clone() } else { sequential.clone() };
    print_solution(&sequential, &props);
    print_solution(&global, &props);

    let errors = best.relative_errors(&props);
    let unreachable: Vec<String> = props
        .iter()
        .enumerate()
        .filter(|(k, _)| errors[*k].abs() > args.tolerance)
        .map(|(k, p)| {
            format!(
                "{} = {} (its model reaches [{:.4}, {:.4}] within the ranges; nearest reachable jointly: {:.4})",
                p.name, p.target, reach[k].0, reach[k].1, best.predicted[k]
            )
        })
        .collect();
    let mut record = json!({
        "targets": file.targets,
        "engine": args.engine,
        "space": { "names": space.names, "ranges": space.ranges, "base": space.base, "free": space.free },
        "reachable_ranges": props.iter().zip(&reach).map(|(p, r)| (p.name.clone(), json!(r))).collect::<serde_json::Map<_, _>>(),
        "sequential": { "parameters": named(&space, &sequential.parameters), "predicted": by_property(&props, &sequential.predicted), "stages": stages, "objective": sequential.objective },
        "global": { "parameters": named(&space, &global.parameters), "predicted": by_property(&props, &global.predicted), "objective": global.objective },
        "method": best.method,
        "parameters": named(&space, &best.parameters),
        "predicted": by_property(&props, &best.predicted),
        "reachable": unreachable.is_empty(),
    });
    if !unreachable.is_empty() {
        output::write_json(&args.out.join("calibration.json"), &record).map_err(Failure::Run)?;
        return Err(input_error(format!(
            "{}: targets not reachable within the parameter ranges (tolerance {:.1} %):\n  {}\nnearest reachable values are in {}",
            args.targets.display(),
            100.0 * args.tolerance,
            unreachable.join("\n  "),
            args.out.join("calibration.json").display()
        )));
    }

    let mut final_solution = best;
    let mut met = true;
    if args.verify {
        let seeds = crate::commands::parse_seeds("--seeds", &args.seeds)?;
        let settings = closed_loop::LoopSettings { tolerance: args.tolerance, max_refinements: args.max_refinements };
        let runs = RunStore::open(&args.out.join("verify")).map_err(Failure::Run)?;
        let verified = closed_loop::verify_surrogate_calibration(
            &space,
            &props,
            &final_solution.parameters,
            &settings,
            &mut |x, k| {
                let measured = measure_on_engine(&args, &runs, &file.test, &space, x, k, &seeds, &props)?;
                print_run(k, &props, &measured);
                Ok(measured)
            },
        )
        .map_err(Failure::Run)?;
        let (outcome, identifiability) = (&verified.outcome, &verified.identifiability);
        let best_run = outcome.best_run();
        for id in identifiability.iter().filter(|i| !i.pinned) {
            println!(
                "not pinned: {} = {:.4} meets every target anywhere in [{:.4}, {:.4}] ({:.0} % of its range)",
                id.parameter,
                id.value,
                id.interval[0],
                id.interval[1],
                100.0 * id.share_of_range
            );
        }
        let by_target = |v: &[f64]| by_property(&props, v);
        let predicted = verified.predicted.clone();
        record["parameters"] = json!(named(&space, &best_run.parameters));
        record["predicted"] = json!(by_target(&predicted));
        record["achieved"] = json!(by_target(&best_run.measured.mean));
        record["achieved_scatter_of_mean"] = json!(by_target(&best_run.measured.scatter_of_mean));
        record["relative_error"] = json!(by_target(&best_run.misses));
        record["allowed_relative_error"] = json!(by_target(&best_run.allowed));
        record["worst_relative_error"] = json!(best_run.worst());
        record["verified"] = json!(best_run.met());
        record["seeds"] = json!(seeds);
        record["identifiability"] = json!(identifiability);
        record["verification_runs"] = json!(outcome
            .runs
            .iter()
            .map(|r| json!({
                "kind": r.kind,
                "accepted": r.accepted,
                "trust_radius": r.radius,
                "parameters": named(&space, &r.parameters),
                "achieved": by_target(&r.measured.mean),
                "scatter_of_mean": by_target(&r.measured.scatter_of_mean),
                "relative_error": by_target(&r.misses),
                "misfit": r.misfit,
                "worst_relative_error": r.worst(),
            }))
            .collect::<Vec<_>>());
        met = best_run.met();
        final_solution = Solution {
            method: format!("{} verified", final_solution.method),
            objective: best_run.misfit,
            predicted,
            parameters: best_run.parameters.clone(),
        };
    }
    output::write_json(&args.out.join("calibration.json"), &record).map_err(Failure::Run)?;
    let params_file = params_toml(&args, &space, &final_solution.parameters)?;
    output::write_atomic(&args.out.join("params.toml"), params_file.as_bytes()).map_err(Failure::Run)?;
    println!("wrote {} and {}", args.out.join("calibration.json").display(), args.out.join("params.toml").display());
    if !met {
        return Err(Failure::Run(anyhow::anyhow!(
            "the DE model missed the targets by up to {:.1} % after {} refinements (tolerance {:.1} %, or twice \
             the seed scatter of the mean); see {}",
            100.0 * record["worst_relative_error"].as_f64().unwrap_or(f64::NAN),
            args.max_refinements,
            100.0 * args.tolerance,
            args.out.join("calibration.json").display()
        )));
    }
    Ok(())
}

fn print_solution(s: &Solution, props: &[Property]) {
    let parts: Vec<String> =
        props.iter().zip(&s.predicted).map(|(p, v)| format!("{} {v:.4} (target {:.4})", p.name, p.target)).collect();
    println!("{:10} SR prediction: {}", s.method, parts.join(", "));
}

fn print_run(run: usize, props: &[Property], m: &closed_loop::Measured) {
    let line: Vec<String> = props
        .iter()
        .zip(m.mean.iter().zip(&m.scatter_of_mean))
        .map(|(p, (got, sd))| format!("{} {got:.4} ± {sd:.4} ({:+.2} %)", p.name, 100.0 * (got - p.target) / p.target))
        .collect();
    println!("verify {run}: {}", line.join(", "));
}

/// The engine's properties at the parameters, on every seed (in parallel).
/// Each seed's run is kept in OUT/verify/ (a rerun of an interrupted
/// verification reads it back), and its curve and properties are written to
/// OUT/verify/run_N/seed_S/.
#[allow(clippy::too_many_arguments)]
fn measure_on_engine(
    args: &CalibrateArgs,
    runs: &RunStore,
    test: &str,
    space: &Space,
    x: &[f64],
    iteration: usize,
    seeds: &[u64],
    props: &[Property],
) -> anyhow::Result<closed_loop::Measured> {
    use rayon::prelude::*;
    let parameters = match calibrated_parameters(args, space, x) {
        Ok(p) => p,
        Err(Failure::Input(e) | Failure::Run(e)) => return Err(e),
    };
    let per_seed: Vec<Vec<Option<f64>>> = seeds
        .par_iter()
        .map(|&seed| -> anyhow::Result<Vec<Option<f64>>> {
            let key = RunKey::new(test, &args.engine, &parameters, &EffectSet::none(), seed);
            let kept = runs.get_or_run(&format!("seed_{seed}"), &key, || {
                let dir = args.out.join("verify").join(format!("run_{iteration}")).join(format!("seed_{seed}"));
                std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
                let threads = if seeds.len() > 1 { Some(1) } else { None };
                let options = EngineOptions { threads, workdir: Some(dir.join("engine")), mpi_ranks: None };
                let outcome = virtual_tests::run_quietly(test, &args.engine, &options, &parameters, seed)
                    .map_err(|e| e.context(format!("verification run {iteration}, seed {seed}, on {}", args.engine)))?;
                output::write_atomic(&dir.join("curve.csv"), output::curve_csv(&outcome.curve).as_bytes())?;
                output::write_json(
                    &dir.join("properties.json"),
                    &json!({ "parameters": named(space, x), "seed": seed, "properties": outcome.properties }),
                )?;
                Ok(outcome.properties)
            })?;
            Ok(props.iter().map(|p| kept.value.get(&p.name).copied().flatten()).collect())
        })
        .collect::<anyhow::Result<_>>()?;
    Ok(closed_loop::Measured::of_seeds(&per_seed, props.len()))
}

/// The base parameters (`--params`, `--set`) with the calibrated values of `x` on top.
fn calibrated_parameters(args: &CalibrateArgs, space: &Space, x: &[f64]) -> Result<config::Parameters, Failure> {
    let mut overrides = args.parameters.set.clone();
    overrides.extend(space.names.iter().zip(x).map(|(n, v)| format!("{n}={v}")));
    Ok(config::load(args.parameters.params.as_deref(), &overrides).map_err(|e| Failure::Input(e.into()))?.parameters)
}

/// The whole resolved parameter set, calibrated values included, so that
/// `gepdem simulate --params` and the next calibration stage reproduce the run
/// without knowing which base file and overrides it started from.
fn params_toml(args: &CalibrateArgs, space: &Space, x: &[f64]) -> Result<String, Failure> {
    let parameters = calibrated_parameters(args, space, x)?;
    let calibrated: Vec<String> = space.names.iter().zip(x).map(|(n, v)| format!("{n} = {v}")).collect();
    let body = toml::to_string(&parameters).map_err(|e| Failure::Run(e.into()))?;
    Ok(format!("# Calibrated by gepdem calibrate: {}. Every parameter is resolved.\n\n{body}", calibrated.join(", ")))
}
