//! Blind benchmark of the gap diagnosis: synthetic twins made with withheld
//! effects (each effect at two magnitudes, pairs of effects, and a null twin
//! with none), each diagnosed blind by `gepdem diagnose`, which reads only
//! the experiments folder and its model.toml. Prints per case the truth, the
//! verdict, the recovered magnitude and the held-out gap closed, then:
//! top-1 identification accuracy, the false-positive rate on the null twin,
//! the error in the recovered magnitude, and the mean fraction of the gap
//! closed on held-out tests.
//!
//! `cargo bench --bench diagnosis_blind` (about 60 minutes on two cores;
//! `-- --only NAME` runs the cases whose name contains NAME). Runs are
//! cached under target/diagnosis-blind/, so a rerun resumes.
//!
//! Tests: UT, the normal interlaminar model, an AL–AL single-lap joint and a
//! short DCB (50 mm, a0 15 mm, opened to 6 mm) for calibration, the shear
//! interlaminar model held out, on data/diagnosis_quick.toml. The DCB is there
//! because its arms bend: without it adherend plasticity is invisible (the
//! interlaminar models' adherends are rigid and a lap joint's barely yield).
//! Shear's adherends are rigid, so plasticity's held-out gap is nil.
//!
//! `-- --set KEY=VALUE` (repeatable) overrides the model for the twins, and so
//! for the diagnoses, which read the twin's model.toml; given at all, it
//! replaces the default DCB overrides. `-- --tests ut,normal,shear,slj
//! --held-out shear --set none=` is the earlier suite without the DCB.
//!
//! `-- --seeds LIST` sets the model's packing seeds; by default the bench
//! leaves them to `diagnose` (1,2,3), as a user would.
//!
//! `GEPDEM_BIN=/path/to/gepdem` runs that binary instead of the one cargo built.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

struct Case {
    name: &'static str,
    effects: &'static str,
}

const CASES: &[Case] = &[
    Case { name: "null", effects: "" },
    Case { name: "compression_lo", effects: "compression_stiffening=5" },
    Case { name: "compression_hi", effects: "compression_stiffening=15" },
    Case { name: "plasticity_lo", effects: "adherend_plasticity=120" },
    Case { name: "plasticity_hi", effects: "adherend_plasticity=60" },
    Case { name: "rate_lo", effects: "strain_rate=0.05" },
    Case { name: "rate_hi", effects: "strain_rate=0.15" },
    Case { name: "voids_lo", effects: "voids=0.08" },
    Case { name: "voids_hi", effects: "voids=0.2" },
    Case { name: "interface_lo", effects: "interface_degradation=0.7" },
    Case { name: "interface_hi", effects: "interface_degradation=0.4" },
    Case { name: "stiffening_lo", effects: "large_strain_stiffening=0.8" },
    Case { name: "stiffening_hi", effects: "large_strain_stiffening=2.5" },
    Case { name: "pair_voids_interface", effects: "voids=0.15,interface_degradation=0.6" },
    Case { name: "pair_rate_stiffening", effects: "strain_rate=0.1,large_strain_stiffening=1.5" },
    Case { name: "pair_compression_plasticity", effects: "compression_stiffening=6,adherend_plasticity=80" },
];

/// The default test set; `-- --tests LIST --held-out NAME` chooses another
/// (`ut,normal,shear,slj,enf` lets adherend plasticity show: the ENF's arms
/// yield, a lap joint's adherends barely do).
const TESTS: &str = "ut,normal,shear,slj,dcb";
const HELD_OUT: &str = "shear";
/// The default suite's DCB: short enough to run past its peak in a few minutes.
const OVERRIDES: [&str; 3] = ["dcb.dcb_length_mm=50", "dcb.dcb_crack_length_mm=15", "dcb.dcb_max_opening_mm=6"];

fn gepdem(args: &[&str]) -> Result<String, String> {
    // GEPDEM_BIN runs a copy, so that rebuilding during a long suite cannot change it midway.
    let bin = std::env::var("GEPDEM_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_gepdem").to_string());
    let out = Command::new(bin).args(args).output().map_err(|e| e.to_string())?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).to_string())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).to_string())
    }
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_default()).unwrap_or(serde_json::Value::Null)
}

struct Outcome {
    correct: bool,
    /// Per withheld effect the verdict names, when it names every withheld one.
    magnitude_errors: Vec<f64>,
    /// Per such effect: whether its withheld value lies in the interval the tests cannot tell apart.
    truth_in_interval: Vec<bool>,
    held_out_closed: Option<f64>,
}

/// What every case of one suite shares.
struct Suite {
    /// The suite's cache folder.
    root: PathBuf,
    model: PathBuf,
    overrides: Vec<String>,
    tests: String,
    held_out: String,
    /// The model's packing seeds; `None` leaves them to `diagnose`.
    seeds: Option<String>,
}

fn run_case(suite: &Suite, k: usize, case: &Case) -> Result<Outcome, String> {
    let Suite { root, model, overrides, tests, held_out, seeds } = suite;
    let dir = root.join(case.name);
    let (twin, diag) = (dir.join("twin"), dir.join("diagnosis"));
    let seed = (100 + k).to_string();
    // A twin left by an earlier suite with other effects under this name is remade.
    let made: Vec<String> = read_json(&twin.join("truth.json"))["effects"]
        .as_array()
        .map(|a| a.iter().map(|e| format!("{}={}", e["effect"].as_str().unwrap_or(""), e["value"])).collect())
        .unwrap_or_default();
    let wanted: Vec<String> = case
        .effects
        .split(',')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let (n, v) = s.split_once('=').unwrap_or((s, ""));
            format!("{n}={}", v.parse::<f64>().map_or(serde_json::Value::Null, |v| serde_json::json!(v)))
        })
        .collect();
    if twin.join("truth.json").exists() && made != wanted {
        let _ = std::fs::remove_dir_all(&dir);
    }
    if !twin.join("truth.json").exists() {
        let mut args: Vec<&str> = vec![
            "twin",
            "--effects",
            case.effects,
            "--tests",
            tests,
            "--held-out",
            held_out,
            "--specimens",
            "4",
            "--noise",
            "0.01",
            "--seed",
            &seed,
            "--params",
            model.to_str().unwrap(),
            "--out",
            twin.to_str().unwrap(),
        ];
        for o in overrides {
            args.extend(["--set", o.as_str()]);
        }
        gepdem(&args)?;
    }
    let started = Instant::now();
    let mut args = vec!["diagnose", "--experiments", twin.to_str().unwrap(), "--out", diag.to_str().unwrap()];
    if let Some(seeds) = seeds {
        args.extend(["--seeds", seeds.as_str()]);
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
                    (
                        e["effect"].as_str().unwrap_or("").to_string(),
                        e["parameter"].as_str().unwrap_or("").to_string(),
                        e["value"].as_f64().unwrap_or(f64::NAN),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    // A pair's verdict names both effects, `a+b`: it is right when every
    // effect it names was withheld, and complete when it names them all.
    let named: Vec<&str> = verdict.split(gepdem::diagnosis::PAIR_SEPARATOR).collect();
    let correct =
        if withheld.is_empty() { verdict == "none" } else { named.iter().all(|n| withheld.iter().any(|w| w.0 == *n)) };
    let complete = correct && !withheld.is_empty() && withheld.iter().all(|w| named.contains(&w.0.as_str()));
    let top = &d["ranking"][0];
    let (mut recovered, mut magnitude_errors, mut intervals, mut truth_in_interval) = (vec![], vec![], vec![], vec![]);
    if complete {
        for (_, parameter, value) in &withheld {
            let v = top["parameters"][parameter.as_str()].as_f64().unwrap_or(f64::NAN);
            let i = &top["parameter_interval"][parameter.as_str()];
            let (lo, hi) = (i[0].as_f64().unwrap_or(f64::NAN), i[1].as_f64().unwrap_or(f64::NAN));
            recovered.push(format!("{v:.3}"));
            magnitude_errors.push((v - value).abs() / value.abs());
            intervals.push(format!("{lo:.3}–{hi:.3}"));
            truth_in_interval.push(lo <= *value && *value <= hi);
        }
    }
    let or_dash = |v: Vec<String>| if v.is_empty() { "-".to_string() } else { v.join("/") };
    let held_out_closed =
        if correct && !withheld.is_empty() { top["held_out_gap_closed_fraction"].as_f64() } else { None };
    println!(
        "{:<28} {:<52} {:<24} {:>10} {:>8} {:>15} {:>10} {:>7.0}",
        case.name,
        if case.effects.is_empty() { "(none)" } else { case.effects },
        verdict,
        or_dash(recovered),
        or_dash(magnitude_errors.iter().map(|e| format!("{:.0} %", 100.0 * e)).collect()),
        or_dash(intervals),
        held_out_closed.map_or("-".into(), |c| format!("{:.0} %", 100.0 * c)),
        wall
    );
    Ok(Outcome { correct, magnitude_errors, truth_in_interval, held_out_closed })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let only = flag("--only");
    let tests = flag("--tests").unwrap_or_else(|| TESTS.to_string());
    let held_out = flag("--held-out").unwrap_or_else(|| HELD_OUT.to_string());
    let seeds = flag("--seeds");
    let given: Vec<String> = args.windows(2).filter(|w| w[0] == "--set").map(|w| w[1].clone()).collect();
    // `--set none=` asks for no overrides at all.
    let overrides: Vec<String> = if given.is_empty() {
        OVERRIDES.iter().map(|o| o.to_string()).collect()
    } else {
        given.into_iter().filter(|o| o != "none=").collect()
    };
    // Each test set and set of overrides gets its own cache.
    let suffix: String = overrides.iter().map(|o| format!("+{}", o.replace(['.', '='], "_"))).collect();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("target/diagnosis-blind/{}{suffix}", tests.replace(',', "-")));
    let model = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/diagnosis_quick.toml");
    println!(
        "blind diagnosis benchmark: tests {tests} (held out: {held_out}), 4 specimens, 1 % noise, model seeds {}, \
         overrides [{}]",
        seeds.as_deref().unwrap_or("diagnose's default"),
        overrides.join(" ")
    );
    let suite = Suite { root, model, overrides, tests, held_out, seeds };
    println!(
        "{:<28} {:<52} {:<24} {:>10} {:>8} {:>15} {:>10} {:>7}",
        "case", "withheld", "verdict", "recovered", "error", "interval", "held-out", "wall s"
    );
    let started = Instant::now();
    let mut outcomes = vec![];
    for (k, case) in CASES.iter().enumerate() {
        if only.as_ref().is_some_and(|o| !case.name.contains(o.as_str())) {
            continue;
        }
        match run_case(&suite, k, case) {
            Ok(o) => outcomes.push((case, o)),
            Err(e) => println!("{:<28} failed: {}", case.name, e.lines().last().unwrap_or("")),
        }
    }
    let n = outcomes.len().max(1) as f64;
    let correct = outcomes.iter().filter(|o| o.1.correct).count();
    let nulls: Vec<_> = outcomes.iter().filter(|o| o.0.effects.is_empty()).collect();
    let false_positive = nulls.iter().filter(|o| !o.1.correct).count();
    let errors: Vec<f64> = outcomes.iter().flat_map(|o| o.1.magnitude_errors.iter().copied()).collect();
    let closed: Vec<f64> = outcomes.iter().filter_map(|o| o.1.held_out_closed).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!("\ncases: {}   wall time: {:.0} s", outcomes.len(), started.elapsed().as_secs_f64());
    println!("top-1 identification: {correct}/{} = {:.0} %  (goal ≥ 90 %)", outcomes.len(), 100.0 * correct as f64 / n);
    println!("false positives on the null twin: {false_positive}/{}  (goal 0)", nulls.len());
    println!(
        "recovered magnitude error (every withheld effect named): mean {:.0} %, worst {:.0} %, within 25 %: {}/{}",
        100.0 * mean(&errors),
        100.0 * errors.iter().cloned().fold(0.0, f64::max),
        errors.iter().filter(|e| **e <= 0.25).count(),
        errors.len()
    );
    let intervals: Vec<bool> = outcomes.iter().flat_map(|o| o.1.truth_in_interval.iter().copied()).collect();
    println!(
        "withheld value inside the interval the tests cannot tell apart: {}/{}",
        intervals.iter().filter(|i| **i).count(),
        intervals.len()
    );
    println!(
        "held-out gap closed (correctly identified): mean {:.0} %, worst {:.0} %, ≥ 70 %: {}/{}",
        100.0 * mean(&closed),
        100.0 * closed.iter().cloned().fold(f64::INFINITY, f64::min),
        closed.iter().filter(|c| **c >= 0.7).count(),
        closed.len()
    );
}
