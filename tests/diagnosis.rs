//! The gap diagnosis end to end on cheap tests (bulk UT and the two
//! interlaminar models on a coarse packing): the effects library's physics,
//! synthetic twins that keep their truth apart, and a blind diagnosis that
//! must name the withheld effect, recover its size and close the held-out
//! gap, or answer `none` when nothing was withheld.

mod common;

use std::path::Path;
use std::process::Command;

use gepdem::effects::EffectSet;
use gepdem::engine::EngineOptions;
use gepdem::virtual_tests;

const COARSE: &str = "material.rmin_mm=0.2";

fn run_with(test: &str, overrides: &[&str], effects: &str) -> gepdem::virtual_tests::TestOutcome {
    let p = common::parameters(overrides);
    let options = EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None };
    let effects = EffectSet::parse(effects).unwrap();
    virtual_tests::run_with_effects(test, "native", &options, &p, 1, &effects).unwrap()
}

fn property(o: &gepdem::virtual_tests::TestOutcome, name: &str) -> f64 {
    o.properties[name].unwrap_or_else(|| panic!("{name} missing"))
}

#[test]
fn effects_are_listed_as_json_with_parameter_names_units_and_ranges() {
    let out = Command::new(common::gepdem_bin()).args(["effects", "--json"]).output().unwrap();
    assert!(out.status.success());
    let list: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let list = list.as_array().unwrap();
    assert_eq!(list.len(), gepdem::effects::REGISTRY.len());
    for e in list {
        let p = &e["parameters"][0];
        assert!(e["name"].is_string() && p["name"].is_string() && p["unit"].is_string(), "{e}");
        assert!(p["min"].as_f64().unwrap() < p["max"].as_f64().unwrap(), "{e}");
    }
    let names: Vec<&str> = list.iter().map(|e| e["name"].as_str().unwrap()).collect();
    for wanted in [
        "compression_stiffening",
        "adherend_plasticity",
        "strain_rate",
        "voids",
        "interface_degradation",
        "large_strain_stiffening",
    ] {
        assert!(names.contains(&wanted), "{names:?}");
    }
}

#[test]
fn strain_rate_scales_the_joint_layer_by_the_rate_law_and_leaves_the_bulk_test_alone() {
    let n = 0.1;
    let base = run_with("normal", &[], "");
    let fast = run_with("normal", &[], &format!("strain_rate={n}"));
    let p = common::parameters(&[]);
    // Layer: v/t = 0.05/0.56e-3; bulk: 0.1/20e-3.
    let expected = ((p.joint.load_speed_m_s / (p.joint.adhesive_thickness_mm * 1e-3))
        / (p.ut.grip_speed_m_s / (p.ut.length_mm * 1e-3)))
        .powf(n);
    let ratio = property(&fast, "peak_traction_mpa") / property(&base, "peak_traction_mpa");
    assert!((ratio / expected - 1.0).abs() < 0.03, "peak traction ×{ratio:.4}, the rate law gives ×{expected:.4}");
    let ut = run_with("ut", &[COARSE], "");
    let ut_fast = run_with("ut", &[COARSE], &format!("strain_rate={n}"));
    assert_eq!(ut.properties, ut_fast.properties, "the calibration's own rate must be unchanged");
}

#[test]
fn a_degraded_adhesive_interface_fails_at_the_degraded_strength() {
    let ppa = ["joint.adherend=ppa"];
    let base = run_with("normal", &ppa, "");
    let weak = run_with("normal", &ppa, "interface_degradation=0.5");
    let ratio = property(&weak, "peak_traction_mpa") / property(&base, "peak_traction_mpa");
    // PPA lets go at the interface (Table 5): the peak follows its strength.
    assert!((ratio - 0.5).abs() < 0.04, "peak traction ×{ratio:.3} for an interface at half strength");
}

#[test]
fn voids_soften_and_weaken_the_bulk_and_stiffening_effects_stiffen_it() {
    let base = run_with("ut", &[COARSE], "");
    let porous = run_with("ut", &[COARSE], "voids=0.2");
    assert!(porous.particles < base.particles);
    let removed = (base.particles - porous.particles) as f64 / base.particles as f64;
    assert!(removed > 0.1 && removed < 0.2, "removed {removed:.3} of the particles (grips and gauges stay)");
    let e = |o| property(o, "initial_modulus_mpa");
    assert!(e(&porous) < 0.9 * e(&base), "{} vs {}", e(&porous), e(&base));
    assert!(property(&porous, "tensile_strength_mpa") < property(&base, "tensile_strength_mpa"));
    let stiff = run_with("ut", &[COARSE], "large_strain_stiffening=1.5");
    assert!(property(&stiff, "tensile_strength_mpa") > 1.1 * property(&base, "tensile_strength_mpa"));
}

fn gepdem(args: &[&str], dir: Option<&Path>) -> std::process::Output {
    let mut c = Command::new(common::gepdem_bin());
    c.args(args);
    if let Some(d) = dir {
        c.current_dir(d);
    }
    c.output().unwrap()
}

fn ok(out: &std::process::Output) -> String {
    assert!(out.status.success(), "{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stderr).to_string()
}

fn twin(dir: &Path, effects: &str) {
    ok(&common::cheap_twin(dir, effects));
}

/// `gepdem diagnose` with two seeds; an exact-model twin (`cheap_twin`) is
/// judged without recalibration, since its model was never calibrated.
fn diagnose(experiments: &Path, out: &Path) -> (serde_json::Value, String) {
    diagnose_with(experiments, out, false)
}

fn diagnose_with(experiments: &Path, out: &Path, recalibrate: bool) -> (serde_json::Value, String) {
    let (e, o) = (experiments.to_str().unwrap(), out.to_str().unwrap());
    let mut args = vec!["diagnose", "--experiments", e, "--seeds", "1,2", "--out", o];
    if !recalibrate {
        args.push("--no-recalibration");
    }
    let stderr = ok(&gepdem(&args, None));
    let d = serde_json::from_str(&std::fs::read_to_string(out.join("diagnosis.json")).unwrap()).unwrap();
    (d, stderr)
}

#[test]
fn a_twin_keeps_its_truth_apart_and_the_blind_diagnosis_finds_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (exp, out) = (tmp.path().join("twin"), tmp.path().join("diagnosis"));
    twin(&exp, "interface_degradation=0.5");
    // Nothing diagnose reads names the effect or its value.
    for entry in std::fs::read_dir(&exp).unwrap() {
        let path = entry.unwrap().path();
        if path.file_name().unwrap() == "truth.json" {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        for e in gepdem::effects::REGISTRY {
            for word in [e.name(), e.parameter().name] {
                assert!(!text.contains(word), "{} mentions `{word}`", path.display());
            }
        }
    }
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(exp.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth["effects"][0]["value"], 0.5);
    // With --exact-model, model.toml is the generating model, without the effect.
    let model = gepdem::config::load(Some(&exp.join("model.toml")), &[]).unwrap().parameters;
    assert_eq!(model, common::parameters(&[COARSE]).with_calibration_rate_fixed());

    let (d, _) = diagnose(&exp, &out);
    assert_eq!(d["verdict"], "interface_degradation", "{}", d["summary"]);
    let top = &d["ranking"][0];
    let value = top["parameters"]["interface_strength_factor"].as_f64().unwrap();
    assert!((value / 0.5 - 1.0).abs() < 0.25, "recovered {value}, withheld 0.5");
    let closed = top["held_out_gap_closed_fraction"].as_f64().unwrap();
    assert!(closed >= 0.7, "closes {closed} of the held-out gap");
    assert!(top["held_out_uncertainty"].as_f64().unwrap() < 0.2);
    assert!(d["gaps"].as_array().unwrap().iter().any(|g| g["significant"] == true && g["role"] == "held_out"));
    for file in ["gap_map.svg", "curves_shear.svg", "gap_map_with_interface_degradation.svg"] {
        assert!(out.join(file).exists(), "{file}");
    }
    // Located at the largest gap the diagnosis may look at: the calibration tests here.
    assert!(d["location"]["summary"].as_str().unwrap().contains("normal"), "{}", d["location"]);
    // A second run resumes from the run cache: no simulation is redone.
    let (again, stderr) = diagnose(&exp, &out);
    assert!(!stderr.contains("] run "), "reran simulations:\n{stderr}");
    assert_eq!(again["ranking"][0]["parameters"], top["parameters"]);
}

#[test]
fn a_twin_with_two_effects_is_named_as_the_pair_with_both_magnitudes() {
    let tmp = tempfile::tempdir().unwrap();
    let (exp, out) = (tmp.path().join("twin"), tmp.path().join("diagnosis"));
    // Voids soften the bulk (UT), a weak interface the interlaminar models:
    // either alone fits part of the pattern.
    twin(&exp, "voids=0.15,interface_degradation=0.6");
    let (d, _) = diagnose(&exp, &out);
    let verdict = d["verdict"].as_str().unwrap();
    let mut named: Vec<&str> = verdict.split(gepdem::diagnosis::PAIR_SEPARATOR).collect();
    named.sort();
    assert_eq!(named, ["interface_degradation", "voids"], "{}", d["summary"]);
    let top = &d["ranking"][0];
    for (parameter, withheld) in [("void_fraction", 0.15), ("interface_strength_factor", 0.6)] {
        let value = top["parameters"][parameter].as_f64().unwrap();
        assert!((value / withheld - 1.0).abs() < 0.25, "{parameter}: recovered {value}, withheld {withheld}");
    }
    // The pair closes clearly more than its better member alone.
    let single = d["ranking"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| !r["effect"].as_str().unwrap().contains(gepdem::diagnosis::PAIR_SEPARATOR))
        .unwrap();
    let gain = top["gap_closed_fraction"].as_f64().unwrap() - single["gap_closed_fraction"].as_f64().unwrap();
    assert!(gain >= gepdem::diagnosis::PAIR_MIN_GAIN, "the pair gains only {gain}: {}", d["summary"]);
    assert!(top["held_out_gap_closed_fraction"].as_f64().unwrap() >= 0.7, "{}", d["summary"]);
    assert!(out.join(format!("gap_map_with_{verdict}.svg")).exists());
}

#[test]
fn a_null_twin_gives_the_verdict_none() {
    let tmp = tempfile::tempdir().unwrap();
    let (exp, out) = (tmp.path().join("twin"), tmp.path().join("diagnosis"));
    twin(&exp, "");
    let (d, _) = diagnose(&exp, &out);
    assert_eq!(d["verdict"], "none", "{}", d["summary"]);
    let summary = d["summary"].as_str().unwrap();
    assert!(summary.contains("no gap exceeds") || summary.contains("no effect is confirmed"), "{summary}");
}

/// A UT series at three nominal strain rates (1/s) of an adhesive whose
/// stiffness and strength follow (rate)^0.2, the model calibrated by the twin
/// on the slowest as a lab would, the middle rate for validation and the
/// fastest held out.
fn realistic_rate_twin(dir: &Path) {
    let out = Command::new(common::gepdem_bin())
        .args(["twin", "--effects", "strain_rate=0.2", "--tests", "ut", "--rates", "0.01,0.03,0.05"])
        .args(["--validation", "ut_0p03_per_s", "--held-out", "ut_0p05_per_s", "--specimens", "3"])
        .args(["--noise", "0.01", "--seed", "5", "--set", COARSE, "--out"])
        .arg(dir)
        .output()
        .unwrap();
    ok(&out);
}

#[test]
fn a_calibrated_model_of_a_rate_series_is_diagnosed_and_held_out_data_never_move_the_verdict() {
    let tmp = tempfile::tempdir().unwrap();
    let (exp, out) = (tmp.path().join("twin"), tmp.path().join("diagnosis"));
    realistic_rate_twin(&exp);
    // model.toml is calibrated on the slowest rate, not the generating model,
    // and records the rate it was calibrated at.
    let model = gepdem::config::load(Some(&exp.join("model.toml")), &[]).unwrap().parameters;
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(exp.join("truth.json")).unwrap()).unwrap();
    let generating: gepdem::config::Parameters = toml::from_str(truth["generating_model"].as_str().unwrap()).unwrap();
    assert_ne!(model.material.sb_emod_mpa, generating.material.sb_emod_mpa);
    assert_eq!(model.material.calibration_rate_per_s.value(), Some(0.01));
    let stage = &truth["calibration"]["stages"][0];
    let best = &stage["outcome"]["runs"][stage["outcome"]["best"].as_u64().unwrap() as usize];
    let first = &stage["outcome"]["runs"][0];
    assert!(best["misfit"].as_f64().unwrap() <= first["misfit"].as_f64().unwrap(), "{stage}");

    let (d, _) = diagnose_with(&exp, &out, true);
    assert_eq!(d["verdict"], "strain_rate", "{}", d["summary"]);
    let top = &d["ranking"][0];
    let n = top["parameters"]["rate_exponent"].as_f64().unwrap();
    assert!((n / 0.2 - 1.0).abs() < 0.3, "recovered n = {n}, withheld 0.2: {}", d["summary"]);
    let [lo, hi] = [0, 1].map(|i| top["parameter_interval"]["rate_exponent"][i].as_f64().unwrap());
    assert!(lo < n && n <= hi && lo > 0.0, "interval [{lo}, {hi}] about {n}");
    let closed = top["held_out_gap_closed_fraction"].as_f64().unwrap();
    assert!(closed >= 0.6, "closes {closed} of the held-out gap: {}", d["summary"]);
    assert_eq!(top["fitted_on"], "calibration, validation");

    // The held-out specimens carry 1.5 times the load: the verdict and the
    // fitted exponent are bit-identical, only the held-out check moves.
    let (leaky, leaky_out) = (tmp.path().join("leaky"), tmp.path().join("leaky_diagnosis"));
    std::fs::create_dir_all(&leaky).unwrap();
    for entry in std::fs::read_dir(&exp).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let text = if name.starts_with("ut_0p05_per_s") && name.ends_with(".csv") {
            let mut lines = text.lines();
            let header = lines.next().unwrap().to_string();
            let scaled: Vec<String> = lines
                .map(|l| {
                    let (x, y) = l.split_once(',').unwrap();
                    format!("{x},{:.9e}", 1.5 * y.parse::<f64>().unwrap())
                })
                .collect();
            format!("{header}\n{}\n", scaled.join("\n"))
        } else {
            text
        };
        std::fs::write(leaky.join(&name), text).unwrap();
    }
    // The model runs are the same: the first diagnosis's run cache serves.
    std::fs::create_dir_all(&leaky_out).unwrap();
    for entry in std::fs::read_dir(out.join("runs")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::create_dir_all(leaky_out.join("runs")).unwrap();
        std::fs::copy(&path, leaky_out.join("runs").join(path.file_name().unwrap())).unwrap();
    }
    let (l, _) = diagnose_with(&leaky, &leaky_out, true);
    assert_eq!(l["verdict"], d["verdict"], "{}", l["summary"]);
    for (a, b) in l["ranking"].as_array().unwrap().iter().zip(d["ranking"].as_array().unwrap()) {
        for key in [
            "effect",
            "parameters",
            "parameter_uncertainty",
            "parameter_interval",
            "gap_closed_fraction",
            "uncertainty",
        ] {
            assert_eq!(a[key], b[key], "{key} moved with the held-out data");
        }
    }
    assert_eq!(l["screening"], d["screening"]);
    let moved = l["ranking"][0]["held_out_gap_closed_fraction"].as_f64().unwrap();
    assert!((moved - closed).abs() > 0.05, "the held-out check ignored the held-out data: {moved} vs {closed}");
}

#[test]
fn bad_diagnosis_input_fails_at_once_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = tmp.path().join("twin");
    let bad = gepdem(&["twin", "--effects", "squeeze=2", "--out", exp.to_str().unwrap()], None);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown effect `squeeze`"));
    let bad = gepdem(&["twin", "--effects", "voids=0.9", "--out", exp.to_str().unwrap()], None);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("void_fraction"));
    let bad = gepdem(&["twin", "--tests", "ut", "--held-out", "ut", "--out", exp.to_str().unwrap()], None);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("calibration test"));
    let bad = gepdem(&["twin", "--tests", "ut", "--rates", "0.01,-2", "--out", exp.to_str().unwrap()], None);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("`-2` is not a strain rate"));
    let bad = gepdem(&["twin", "--tests", "ut", "--validation", "dcb", "--out", exp.to_str().unwrap()], None);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--validation dcb: not among the tests made"));
    // An experiments folder without model.toml and no --model.
    twin(&exp, "");
    std::fs::remove_file(exp.join("model.toml")).unwrap();
    let bad = gepdem(
        &["diagnose", "--experiments", exp.to_str().unwrap(), "--out", tmp.path().join("d").to_str().unwrap()],
        None,
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("model.toml"), "{}", String::from_utf8_lossy(&bad.stderr));
}

#[test]
fn a_rerun_twin_reads_its_kept_runs_back_and_keeps_them_out_of_the_experiments() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = tmp.path().join("twin");
    twin(&exp, "");
    let runs = tmp.path().join("twin.runs");
    assert!(!exp.join("runs").exists(), "the run store is inside the experiments folder");
    let kept: Vec<std::path::PathBuf> = std::fs::read_dir(&runs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("ut_1_"))
        .collect();
    assert_eq!(kept.len(), 1, "one kept run for the first UT specimen: {kept:?}");
    // Double the kept curve's stress: a rerun that reads the store back writes
    // the doubled specimen, one that runs again writes the original.
    let mut record: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&kept[0]).unwrap()).unwrap();
    for y in record["value"]["y"].as_array_mut().unwrap() {
        *y = serde_json::json!(2.0 * y.as_f64().unwrap());
    }
    std::fs::write(&kept[0], record.to_string()).unwrap();
    let peak = |text: &str| -> f64 {
        text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap()).fold(0.0, f64::max)
    };
    let before = peak(&std::fs::read_to_string(exp.join("ut_1.csv")).unwrap());
    twin(&exp, "");
    let after = peak(&std::fs::read_to_string(exp.join("ut_1.csv")).unwrap());
    assert!((after / before - 2.0).abs() < 0.05, "the rerun ran the specimen again: {before} then {after}");
}
