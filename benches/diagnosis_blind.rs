//! Blind benchmark of the gap diagnosis on realistic twins: synthetic
//! experiments made with withheld effects, their model calibrated by `gepdem
//! twin` on the twin's own calibration tests (as a lab calibrates on data
//! that carry the effect), each diagnosed blind by `gepdem diagnose`, which
//! reads only the experiments folder and its model.toml.
//!
//! `cargo bench --bench diagnosis_blind [-- OPTIONS]` (about 90 minutes on
//! two cores from nothing):
//! - `--draw-seed S` repeats a draw. Without it the seed is taken from the
//!   clock and printed first: a headline figure comes from a seed that was
//!   never used while the diagnosis was tuned.
//! - `--exact-model` diagnoses the generating models instead (`twin --exact-model`).
//! - `--only NAME` runs the cases whose name contains NAME.
//!
//! The draw: each effect twice, its magnitude uniform over the effect's
//! detectable range (measured first, below) less ±10 % about its screening
//! value; four pairs of distinct effects drawn the same way; three null twins
//! on different seeds and test sets.
//!
//! Detectable range: on the base model, each effect at six magnitudes from
//! its neutral value to the far end of its range; a magnitude is detectable
//! when some phase of some bench test moves by more than twice the combined
//! scatter (the model's seed-to-seed scatter on three seeds, counted for both
//! the twin and the model). `gepdem effects --json` lists each effect's
//! declared range; the bench prints both.
//!
//! Tests: UT and the normal interlaminar model calibrate; an AL–AL single-lap
//! joint and a short DCB (50 mm, a0 15 mm, opened to 6 mm) are validation
//! tests; the shear interlaminar model is held out; model
//! data/diagnosis_quick.toml.
//!
//! Scoring is strict: a single withheld effect is found only when the verdict
//! is that effect, a pair only when the verdict names both. The bench prints
//! strict top-1, the nulls' verdicts, magnitude errors (within 30 %) and the
//! held-out closure of the correctly named.
//!
//! Runs are cached under target/diagnosis-blind/<code revision>/: a build of
//! other code never reuses them. `GEPDEM_BIN=/path/to/gepdem` runs that
//! binary instead of the one cargo built.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use gepdem::effects::{Effect, EffectSet, REGISTRY};

const TESTS: &str = "ut,normal,shear,slj,dcb";
const VALIDATION: &str = "slj,dcb";
const HELD_OUT: &str = "shear";
/// The short DCB: run past its peak in seconds.
const OVERRIDES: [&str; 3] = ["dcb.dcb_length_mm=50", "dcb.dcb_crack_length_mm=15", "dcb.dcb_max_opening_mm=6"];
const SPECIMENS: &str = "3";
/// Magnitudes tried between neutral and the far end, as fractions of that distance.
const PROBES: [f64; 6] = [0.05, 0.1, 0.2, 0.35, 0.6, 1.0];
const PAIRS: usize = 4;

fn bin() -> String {
    std::env::var("GEPDEM_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_gepdem").to_string())
}

fn gepdem(args: &[String]) -> Result<String, String> {
    let out = Command::new(bin()).args(args).output().map_err(|e| e.to_string())?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).to_string())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).to_string())
    }
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_default()).unwrap_or(serde_json::Value::Null)
}

/// The revision of the binary the bench runs: its git revision and a hash of its bytes.
fn revision() -> String {
    gepdem::code_revision::of_binary(Path::new(&bin()))
}

fn model_parameters(model: &Path, overrides: &[String]) -> gepdem::config::Parameters {
    gepdem::config::load(Some(model), overrides).expect("the bench's model loads").parameters
}

/// Per effect, the detectable range [lo, hi] measured on the base model.
fn detectable_ranges(model: &Path, overrides: &[String], cache: &Path) -> Vec<(f64, f64)> {
    if let Ok(text) = std::fs::read_to_string(cache) {
        if let Ok(v) = serde_json::from_str::<Vec<(f64, f64)>>(&text) {
            return v;
        }
    }
    let base = model_parameters(model, overrides).with_calibration_rate_fixed();
    let options = gepdem::engine::EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None };
    let tests: Vec<&str> = TESTS.split(',').collect();
    let phases = |test: &str, effects: &EffectSet, seed: u64| -> Option<gepdem::diagnosis::phases::PhaseValues> {
        let (xq, yq, ..) = gepdem::diagnosis::twin::quantities(test);
        let o = gepdem::virtual_tests::run_with_effects(test, "native", &options, &base, seed, effects).ok()?;
        gepdem::diagnosis::model_curve(&o, xq, yq).ok()?.phases()
    };
    let base_runs: Vec<Vec<Option<gepdem::diagnosis::phases::PhaseValues>>> =
        tests.par_iter().map(|t| (1..=3).map(|s| phases(t, &EffectSet::none(), s)).collect()).collect();
    let n_tests = tests.len();
    let jobs: Vec<(usize, usize, usize)> = (0..REGISTRY.len())
        .flat_map(|e| (0..PROBES.len()).flat_map(move |p| (0..n_tests).map(move |t| (e, p, t))))
        .collect();
    let probe_value = |e: &dyn Effect, p: usize| {
        let q = e.parameter();
        let far = if (q.max - q.neutral).abs() >= (q.neutral - q.min).abs() { q.max } else { q.min };
        q.neutral + PROBES[p] * (far - q.neutral)
    };
    let moved: Vec<bool> = jobs
        .par_iter()
        .map(|&(e, p, t)| {
            let effect = REGISTRY[e];
            let Some(run) = phases(tests[t], &EffectSet::single(effect, probe_value(effect, p)), 1) else {
                return false;
            };
            gepdem::diagnosis::phases::PHASES.iter().any(|&phase| {
                let values: Vec<f64> = base_runs[t].iter().flatten().filter_map(|b| b.get(phase)).collect();
                let (Some(v), Some(first)) = (run.get(phase), base_runs[t][0].as_ref().and_then(|b| b.get(phase)))
                else {
                    return false;
                };
                if values.len() < 2 {
                    return false;
                }
                let m = values.iter().sum::<f64>() / values.len() as f64;
                let sd = (values.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt();
                let scatter = (sd * 2f64.sqrt()).max(0.01 * m.abs());
                (v - first).abs() > 2.0 * scatter
            })
        })
        .collect();
    let ranges: Vec<(f64, f64)> = REGISTRY
        .iter()
        .enumerate()
        .map(|(e, effect)| {
            let q = effect.parameter();
            let first =
                (0..PROBES.len()).find(|&p| (0..tests.len()).any(|t| moved[(e * PROBES.len() + p) * tests.len() + t]));
            let near = first.map_or(probe_value(*effect, PROBES.len() - 1), |p| probe_value(*effect, p));
            let far = probe_value(*effect, PROBES.len() - 1);
            (near.min(far).max(q.min), near.max(far).min(q.max))
        })
        .collect();
    let _ = std::fs::write(cache, serde_json::to_string(&ranges).unwrap_or_default());
    ranges
}

/// A magnitude uniform over `range` less ±10 % about the screening value.
fn draw(rng: &mut ChaCha8Rng, effect: &dyn Effect, range: (f64, f64)) -> f64 {
    let s = effect.parameter().screening;
    loop {
        let v = rng.random_range(range.0..=range.1);
        if (v - s).abs() > 0.1 * s.abs() {
            return (v * 1e4).round() / 1e4;
        }
    }
}

struct Case {
    name: String,
    effects: String,
    seed: u64,
    tests: String,
    validation: String,
    held_out: String,
}

struct Outcome {
    correct: bool,
    null: bool,
    magnitude_errors: Vec<f64>,
    held_out_closed: Option<f64>,
}

fn run_case(root: &Path, model: &Path, overrides: &[String], exact: bool, case: &Case) -> Result<Outcome, String> {
    let dir = root.join(&case.name);
    let (twin, diag) = (dir.join("twin"), dir.join("diagnosis"));
    if !twin.join("truth.json").exists() {
        let mut args: Vec<String> =
            ["twin", "--effects", &case.effects, "--tests", &case.tests].iter().map(|s| s.to_string()).collect();
        for (flag, v) in [("--validation", &case.validation), ("--held-out", &case.held_out)] {
            if !v.is_empty() {
                args.extend([flag.to_string(), v.clone()]);
            }
        }
        args.extend(["--specimens", SPECIMENS, "--noise", "0.01"].map(String::from));
        args.extend(["--seed".into(), case.seed.to_string(), "--params".into(), model.display().to_string()]);
        args.extend(["--out".into(), twin.display().to_string()]);
        if exact {
            args.push("--exact-model".into());
        }
        for o in overrides {
            args.extend(["--set".into(), o.clone()]);
        }
        gepdem(&args)?;
    }
    let started = Instant::now();
    let mut args: Vec<String> =
        ["diagnose", "--experiments", &twin.display().to_string(), "--out", &diag.display().to_string()]
            .iter()
            .map(|s| s.to_string())
            .collect();
    if exact {
        args.push("--no-recalibration".into());
    }
    gepdem(&args)?;
    let wall = started.elapsed().as_secs_f64();
    let truth = read_json(&twin.join("truth.json"));
    let d = read_json(&diag.join("diagnosis.json"));
    let verdict = d["verdict"].as_str().unwrap_or("?").to_string();
    let withheld: Vec<(String, String, f64)> = truth["effects"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    let s = |k: &str| e[k].as_str().unwrap_or("").to_string();
                    (s("effect"), s("parameter"), e["value"].as_f64().unwrap_or(f64::NAN))
                })
                .collect()
        })
        .unwrap_or_default();
    let mut named: Vec<&str> =
        if verdict == "none" { vec![] } else { verdict.split(gepdem::diagnosis::PAIR_SEPARATOR).collect() };
    named.sort_unstable();
    let mut wanted: Vec<&str> = withheld.iter().map(|w| w.0.as_str()).collect();
    wanted.sort_unstable();
    // Strict: every withheld effect named, and nothing else.
    let correct = named == wanted;
    let top = &d["ranking"][0];
    let mut magnitude_errors = vec![];
    let mut recovered = vec![];
    if correct {
        for (_, parameter, value) in &withheld {
            let v = top["parameters"][parameter.as_str()].as_f64().unwrap_or(f64::NAN);
            recovered.push(format!("{v:.3}"));
            magnitude_errors.push((v - value).abs() / value.abs());
        }
    }
    let held_out_closed =
        if correct && !withheld.is_empty() { top["held_out_gap_closed_fraction"].as_f64() } else { None };
    let dash = |v: Vec<String>| if v.is_empty() { "-".to_string() } else { v.join("/") };
    println!(
        "{:<22} {:<56} {:<36} {:>12} {:>9} {:>9} {:>6.0}",
        case.name,
        if case.effects.is_empty() { "(none)" } else { &case.effects },
        verdict,
        dash(recovered),
        dash(magnitude_errors.iter().map(|e| format!("{:.0} %", 100.0 * e)).collect()),
        held_out_closed.map_or("-".into(), |c| format!("{:.0} %", 100.0 * c)),
        wall
    );
    Ok(Outcome { correct, null: withheld.is_empty(), magnitude_errors, held_out_closed })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let draw_seed: u64 = flag("--draw-seed").and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_secs() % 1_000_000)
    });
    let exact = args.iter().any(|a| a == "--exact-model");
    let only = flag("--only");
    println!("draw seed {draw_seed} (repeat with -- --draw-seed {draw_seed}); binary {}", revision());
    let overrides: Vec<String> = OVERRIDES.iter().map(|o| o.to_string()).collect();
    let model = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/diagnosis_quick.toml");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/diagnosis-blind").join(revision());
    std::fs::create_dir_all(&root).expect("the bench's cache folder");
    let started = Instant::now();
    let ranges = detectable_ranges(&model, &overrides, &root.join("detectable.json"));
    println!(
        "\n{:<24} {:<28} {:>9} {:>21} {:>21}",
        "effect", "parameter", "screening", "detectable (measured)", "declared"
    );
    for (e, r) in REGISTRY.iter().zip(&ranges) {
        let p = e.parameter();
        println!(
            "{:<24} {:<28} {:>9} {:>10.3}–{:<10.3} {:>10.3}–{:<10.3}",
            e.name(),
            p.name,
            p.screening,
            r.0,
            r.1,
            p.detectable.0,
            p.detectable.1
        );
    }
    println!("({:.0} s)", started.elapsed().as_secs_f64());

    let mut rng = ChaCha8Rng::seed_from_u64(draw_seed);
    let mut cases = vec![];
    let standard = |name: String, effects: String, seed: u64| Case {
        name,
        effects,
        seed,
        tests: TESTS.into(),
        validation: VALIDATION.into(),
        held_out: HELD_OUT.into(),
    };
    for (e, effect) in REGISTRY.iter().enumerate() {
        for k in 0..2 {
            let v = draw(&mut rng, *effect, ranges[e]);
            cases.push(standard(
                format!("{}_{k}", effect.name()),
                format!("{}={v}", effect.name()),
                100 + cases.len() as u64,
            ));
        }
    }
    for k in 0..PAIRS {
        let a = rng.random_range(0..REGISTRY.len());
        let b = (a + 1 + rng.random_range(0..REGISTRY.len() - 1)) % REGISTRY.len();
        let (va, vb) = (draw(&mut rng, REGISTRY[a], ranges[a]), draw(&mut rng, REGISTRY[b], ranges[b]));
        cases.push(standard(
            format!("pair_{k}"),
            format!("{}={va},{}={vb}", REGISTRY[a].name(), REGISTRY[b].name()),
            200 + k as u64,
        ));
    }
    cases.push(standard("null_0".into(), String::new(), 300 + draw_seed % 1000));
    cases.push(standard("null_1".into(), String::new(), 301 + draw_seed % 1000));
    cases.push(Case {
        name: "null_2".into(),
        effects: String::new(),
        seed: 302 + draw_seed % 1000,
        tests: "ut,normal,shear,slj".into(),
        validation: "slj".into(),
        held_out: "shear".into(),
    });
    let root = root.join(format!("draw_{draw_seed}{}", if exact { "_exact" } else { "" }));
    println!(
        "\n{} twins ({} withheld, 3 null), {} twins' models {}; tests {TESTS} (validation {VALIDATION}, held out {HELD_OUT}), {SPECIMENS} specimens, 1 % noise",
        cases.len(),
        cases.len() - 3,
        if exact { "exact" } else { "realistic:" },
        if exact { "(the generating models)" } else { "calibrated on UT and normal" }
    );
    println!(
        "{:<22} {:<56} {:<36} {:>12} {:>9} {:>9} {:>6}",
        "case", "withheld", "verdict", "recovered", "error", "held-out", "wall s"
    );
    let mut outcomes = vec![];
    for case in &cases {
        if only.as_ref().is_some_and(|o| !case.name.contains(o.as_str())) {
            continue;
        }
        match run_case(&root, &model, &overrides, exact, case) {
            Ok(o) => outcomes.push(o),
            Err(e) => println!("{:<22} failed: {}", case.name, e.lines().last().unwrap_or("")),
        }
    }
    let withheld: Vec<&Outcome> = outcomes.iter().filter(|o| !o.null).collect();
    let nulls: Vec<&Outcome> = outcomes.iter().filter(|o| o.null).collect();
    let correct = withheld.iter().filter(|o| o.correct).count();
    let errors: Vec<f64> = withheld.iter().flat_map(|o| o.magnitude_errors.iter().copied()).collect();
    let closed: Vec<f64> = withheld.iter().filter_map(|o| o.held_out_closed).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!("\ndraw seed {draw_seed}; wall time {:.0} s", started.elapsed().as_secs_f64());
    println!(
        "strict top-1: {correct}/{} = {:.0} %  (goal ≥ 85 %)",
        withheld.len(),
        100.0 * correct as f64 / withheld.len().max(1) as f64
    );
    println!("nulls giving `none`: {}/{}  (goal all)", nulls.iter().filter(|o| o.correct).count(), nulls.len());
    println!(
        "magnitude within 30 % (named effects): {}/{} = {:.0} %  (goal ≥ 80 %); mean error {:.0} %",
        errors.iter().filter(|e| **e <= 0.3).count(),
        errors.len(),
        100.0 * errors.iter().filter(|e| **e <= 0.3).count() as f64 / errors.len().max(1) as f64,
        100.0 * mean(&errors)
    );
    println!(
        "mean held-out closure (correctly named): {:.0} % over {}  (goal ≥ 60 %)",
        100.0 * mean(&closed),
        closed.len()
    );
}
