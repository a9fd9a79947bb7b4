//! Sensitivity and calibration on SR models of the 300-sample bulk campaign:
//! the paper's Fig. 8 trends, the closed loop through the DE model, and the
//! refusal of unreachable targets and bad target files.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const BULK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/bulk300/dataset.csv");
const TARGETS: [&str; 3] = ["tensile_strength_mpa", "peak_strain", "secant_modulus_mpa"];

fn gepdem(args: &[&str]) -> Command {
    let mut c = Command::new(common::gepdem_bin());
    c.args(args);
    c
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
}

/// `gepdem calibrate --targets T --models (the shared models) --out O` and `extra`.
fn calibrate(targets: &Path, out: &Path, extra: &[&str]) -> Output {
    gepdem(&["calibrate", "--targets"])
        .arg(targets)
        .arg("--models")
        .arg(models())
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Models of the three bulk properties, fitted once for all tests of this file.
fn models() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("models");
        for t in TARGETS {
            let out = dir.join(t);
            let o = gepdem(&["regress", "--data", BULK, "--target", t, "--preset", "thorough", "--generations", "400"])
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            ok(&o);
        }
        (tmp, dir)
    })
    .1
}

#[test]
fn sensitivity_reproduces_the_papers_fig8_rankings() {
    let tmp = tempfile::tempdir().unwrap();
    let o = gepdem(&["sensitivity", "--models"]).arg(models()).arg("--out").arg(tmp.path()).output().unwrap();
    ok(&o);
    let s = json(&tmp.path().join("sensitivity.json"));
    let range = |t: &str, p: &str| s[t]["parameters"][p]["contribution_range"].as_f64().unwrap();
    let total = |t: &str, p: &str| s[t]["parameters"][p]["sobol_total"].as_f64().unwrap();
    // §3.3 (1): f_r then E_m drive the peak strain (paper: increments 5.55 and 1.12); m and α_a matter little.
    assert!(range("peak_strain", "sb_ref_str_mpa") > 2.0 * range("peak_strain", "sb_emod_mpa"));
    assert!(range("peak_strain", "sb_emod_mpa") > range("peak_strain", "sb_rmul"));
    // (2): f_r and m drive the tensile strength; E_m, K, α_a can be omitted.
    for minor in ["sb_emod_mpa", "sb_kratio", "alpha_a"] {
        assert!(total("tensile_strength_mpa", minor) < 0.1, "{minor}");
    }
    assert!(total("tensile_strength_mpa", "sb_ref_str_mpa") > 0.3 && total("tensile_strength_mpa", "sb_rmul") > 0.3);
    // (3): E_m then m drive the secant modulus; f_r does not.
    assert!(range("secant_modulus_mpa", "sb_emod_mpa") > range("secant_modulus_mpa", "sb_rmul"));
    assert!(total("secant_modulus_mpa", "sb_ref_str_mpa") < 0.05);
    // (4): r_min cannot help calibrate any of the three.
    for t in TARGETS {
        assert!(total(t, "rmin_mm") < 0.05, "{t}: r_min total index {}", total(t, "rmin_mm"));
    }
}

/// Targets from a DE run at a parameter set no campaign sample has, on
/// another packing seed than calibration verifies with; all three properties
/// must land within 5 %.
#[test]
fn closed_loop_calibration_lands_within_the_seed_scatter_of_a_de_run_and_profiles_every_parameter() {
    let tmp = tempfile::tempdir().unwrap();
    let truth = tmp.path().join("truth");
    let set = [
        "sb_emod_mpa=3.0",
        "sb_kratio=5.0",
        "sb_rmul=1.2",
        "sb_ref_str_mpa=5.0",
        "rmin_mm=0.12",
        "alpha_a=1.25",
        "beta=0.5",
    ];
    let mut c = gepdem(&["simulate", "--test", "ut", "--seed", "7", "--out"]);
    c.arg(&truth);
    for s in set {
        c.args(["--set", s]);
    }
    ok(&c.output().unwrap());
    let properties = json(&truth.join("result.json"))["properties"].clone();
    let targets = tmp.path().join("targets.toml");
    let lines: Vec<String> = TARGETS.iter().map(|t| format!("{t} = {}", properties[t].as_f64().unwrap())).collect();
    std::fs::write(&targets, format!("[targets]\n{}\n", lines.join("\n"))).unwrap();
    let out = tmp.path().join("calibration");
    let o = calibrate(&targets, &out, &["--verify"]);
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
    ok(&o);
    let cal = json(&out.join("calibration.json"));
    // Each run is the mean of seeds 1-3; the target came from seed 7. A property
    // counts as met within max(3 %, twice the seed scatter of that mean).
    assert_eq!(cal["verified"], true, "{cal}");
    for t in TARGETS {
        let (want, got) = (properties[t].as_f64().unwrap(), cal["achieved"][t].as_f64().unwrap());
        let scatter = cal["achieved_scatter_of_mean"][t].as_f64().unwrap();
        let allowed = 0.03f64.max(2.0 * scatter / want);
        assert!(((got - want) / want).abs() <= allowed, "{t}: achieved {got} ± {scatter}, target {want}");
        assert!(cal["predicted"][t].is_number() && cal["parameters"]["sb_emod_mpa"].is_number());
    }
    // The loop never ends worse than its first run.
    let runs = cal["verification_runs"].as_array().unwrap();
    let misfit = |r: &serde_json::Value| r["misfit"].as_f64().unwrap();
    assert!(runs.iter().map(misfit).fold(f64::INFINITY, f64::min) <= misfit(&runs[0]));
    // Every free parameter is profiled, and each interval holds its value.
    let profile = cal["identifiability"].as_array().unwrap();
    let free = cal["space"]["free"].as_array().unwrap().iter().filter(|f| f == &&serde_json::json!(true)).count();
    assert_eq!(profile.len(), free, "{profile:?}");
    for p in profile {
        let (v, lo, hi) =
            (p["value"].as_f64().unwrap(), p["interval"][0].as_f64().unwrap(), p["interval"][1].as_f64().unwrap());
        assert!(lo <= v && v <= hi && p["pinned"].is_boolean(), "{p}");
    }
    assert!(out.join("params.toml").is_file());
    // The parameters written are a valid parameter file.
    ok(&gepdem(&["params", "--params"]).arg(out.join("params.toml")).output().unwrap());
}

#[test]
fn unreachable_targets_are_reported_with_the_nearest_reachable_values() {
    let tmp = tempfile::tempdir().unwrap();
    let targets = tmp.path().join("targets.toml");
    std::fs::write(&targets, "[targets]\ntensile_strength_mpa = 50.0\nsecant_modulus_mpa = 3.0\n").unwrap();
    let out = tmp.path().join("out");
    let o = calibrate(&targets, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("targets.toml") && err.contains("not reachable") && err.contains("tensile_strength_mpa = 50"),
        "{err}"
    );
    assert!(!err.contains("secant_modulus_mpa = 3"), "a reachable target is not blamed: {err}");
    let cal = json(&out.join("calibration.json"));
    assert_eq!(cal["reachable"], serde_json::json!(false));
    let nearest = cal["predicted"]["tensile_strength_mpa"].as_f64().unwrap();
    let (_, high) = (
        cal["reachable_ranges"]["tensile_strength_mpa"][0].as_f64().unwrap(),
        cal["reachable_ranges"]["tensile_strength_mpa"][1].as_f64().unwrap(),
    );
    assert!(nearest < 50.0 && (nearest - high).abs() < 0.05 * high, "nearest {nearest}, reachable up to {high}");
}

#[test]
fn bad_target_files_are_refused_with_what_is_wrong() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, text: &str| {
        let p = tmp.path().join(name);
        std::fs::write(&p, text).unwrap();
        calibrate(&p, &tmp.path().join("o"), &[])
    };
    for (name, text, needles) in [
        (
            "typo.toml",
            "[targets]\npeak_strain = 1.0\n[fixd]\nbeta = 1\n",
            vec!["typo.toml", "line 3", "unknown field `fixd`"],
        ),
        (
            "nomodel.toml",
            "[targets]\nfracture_energy_n_per_mm = 2.0\n",
            vec!["no model of target `fracture_energy_n_per_mm`", "peak_strain"],
        ),
        ("zero.toml", "[targets]\npeak_strain = 0.0\n", vec!["zero.toml", "`peak_strain` = 0"]),
        (
            "range.toml",
            "[targets]\npeak_strain = 1.0\n[ranges]\nsb_kratio = [5.0, 2.0]\n",
            vec!["sb_kratio = [5, 2] needs min < max"],
        ),
    ] {
        let o = run(name, text);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: `{n}` not in {err}");
        }
    }
}
