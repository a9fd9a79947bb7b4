//! `gepdem reproduce --quick` end to end: the report opens in headless
//! Chromium without script errors and every figure renders; a rerun resumes;
//! bad input fails at once, before any stage starts.

mod common;

use std::path::Path;
use std::process::{Command, Output};
use std::time::Instant;

fn gepdem(args: &[&str]) -> Output {
    Command::new(common::gepdem_bin()).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn chromium(args: &[&str]) -> Output {
    Command::new("chromium")
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"])
        .args(args)
        .output()
        .expect("chromium runs (scripts/test.sh installs Debian's chromium package)")
}

/// The value of `data-NAME="…"` on the dumped `<body>`.
fn body_attribute(dom: &str, name: &str) -> Option<String> {
    let body = &dom[dom.find("<body")?..];
    let tag = &body[..body.find('>')?];
    let key = format!("data-{name}=\"");
    let start = tag.find(&key)? + key.len();
    Some(tag[start..start + tag[start..].find('"')?].to_string())
}

fn modified(path: &Path) -> std::time::SystemTime {
    std::fs::metadata(path).unwrap().modified().unwrap()
}

#[test]
fn quick_reproduce_writes_a_report_that_renders_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = out.to_str().unwrap();
    let run = gepdem(&["reproduce", "--quick", "--out", o]);
    assert!(run.status.success(), "reproduce failed:\n{}", stderr(&run));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    common::assert_report_structure(&html, "native");
    let figures = html.matches("<figure>").count();
    assert!(figures >= 20, "only {figures} figures");

    // In the browser: no script error, and every figure has a drawn box.
    let url = format!("file://{}", out.join("report.html").display());
    let dom = chromium(&["--virtual-time-budget=5000", "--dump-dom", &url]);
    assert!(dom.status.success(), "chromium --dump-dom failed: {}", stderr(&dom));
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert_eq!(body_attribute(&dom, "errors"), None, "script errors in the report");
    assert_eq!(body_attribute(&dom, "figures").as_deref(), Some(figures.to_string().as_str()));
    assert_eq!(body_attribute(&dom, "figures-rendered").as_deref(), Some(figures.to_string().as_str()));

    // The screenshot is kept for a person to look at; it must not be blank.
    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("reproduce-report.png");
    let _ = std::fs::remove_file(&shot);
    let taken = chromium(&[&format!("--screenshot={}", shot.display()), "--window-size=1280,2400", &url]);
    assert!(taken.status.success() && shot.exists(), "no screenshot: {}", stderr(&taken));
    let bytes = std::fs::metadata(&shot).unwrap().len();
    assert!(bytes > 60_000, "the screenshot is {bytes} bytes: a blank page compresses to a few kB");

    // A rerun does nothing; after an interruption it resumes at the unfinished stage.
    let campaign_done = out.join("01_bulk_campaign").join("stage.json");
    let before = modified(&campaign_done);
    let again = gepdem(&["reproduce", "--quick", "--out", o]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(String::from_utf8_lossy(&again.stdout).contains("nothing to run"));
    std::fs::remove_file(out.join("10_gap_diagnosis").join("stage.json")).unwrap();
    let started = Instant::now();
    let resumed = gepdem(&["reproduce", "--quick", "--out", o]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let said = String::from_utf8_lossy(&resumed.stdout);
    assert!(said.contains("resuming at stage 10/11 (gap diagnosis)"), "{said}");
    assert_eq!(modified(&campaign_done), before, "a finished stage was redone");
    // The diagnosis keeps its runs, so resuming it redoes no simulation.
    assert!(started.elapsed().as_secs_f64() < 60.0, "resuming took {:?}", started.elapsed());

    // Validation, the thickness study and the diagnosis run side by side: a
    // resumed validation leaves the finished stages beside it as they are.
    let beside: Vec<_> = ["09_thickness_study", "10_gap_diagnosis"].map(|s| out.join(s).join("stage.json")).into();
    let stamps: Vec<_> = beside.iter().map(|p| modified(p)).collect();
    std::fs::remove_file(out.join("08_validation").join("stage.json")).unwrap();
    let resumed = gepdem(&["reproduce", "--quick", "--out", o]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let said = String::from_utf8_lossy(&resumed.stdout);
    assert!(said.contains("resuming at stage 8/11 (validation runs"), "{said}");
    assert!(said.contains("done stage 8/11") && !said.contains("done stage 9/11"), "{said}");
    for (p, t) in beside.iter().zip(stamps) {
        assert_eq!(modified(p), t, "{} was redone", p.display());
    }
    assert!(out.join("08_validation").join("stage.json").exists());
}

fn assert_refused(o: &Output, needles: &[&str], out: &Path) {
    assert_eq!(o.status.code(), Some(2), "exit status {:?}:\n{}", o.status.code(), stderr(o));
    let e = stderr(o);
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
    assert!(!out.join("01_bulk_campaign").exists(), "work started before the input was checked");
}

#[test]
fn bad_input_is_refused_before_any_stage_starts() {
    let tmp = tempfile::tempdir().unwrap();
    // An --out that cannot be created.
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "").unwrap();
    let out = file.join("out");
    let o = gepdem(&["reproduce", "--quick", "--out", out.to_str().unwrap()]);
    assert_refused(&o, &["--out", "a-file/out", "cannot create"], &out);

    // A corrupt stage folder.
    let out = tmp.path().join("corrupt");
    std::fs::create_dir_all(out.join("03_sensitivity")).unwrap();
    std::fs::write(out.join("03_sensitivity").join("stage.json"), "{\"stage\": ").unwrap();
    let o = gepdem(&["reproduce", "--quick", "--out", out.to_str().unwrap()]);
    assert_refused(&o, &["03_sensitivity/stage.json is corrupt", "delete"], &out);

    // A stage marked done whose output is damaged.
    let out = tmp.path().join("damaged");
    let stages = gepdem::reproduce::plan::stages(
        &gepdem::reproduce::plan::Settings { quick: true, engine: "native".into(), ..Default::default() },
        &Default::default(),
    );
    let sensitivity = &stages[2];
    std::fs::create_dir_all(out.join(sensitivity.folder)).unwrap();
    let fake = serde_json::json!({
        "stage": sensitivity.folder, "status": "done", "wall_s": 1.0,
        "fingerprint": gepdem::reproduce::runner::fingerprint_of(sensitivity),
    });
    std::fs::write(out.join(sensitivity.folder).join("stage.json"), fake.to_string()).unwrap();
    let o = gepdem(&["reproduce", "--quick", "--out", out.to_str().unwrap()]);
    assert_refused(&o, &["marked done", "sensitivity.json is missing"], &out);

    // An experiments folder that fails validation.
    let exp = tmp.path().join("experiments");
    std::fs::create_dir_all(&exp).unwrap();
    std::fs::write(exp.join("manifest.toml"), "[tests.ut]\ntest = \"ut\"\nrole = \"calibration\"\n").unwrap();
    let out = tmp.path().join("with-experiments");
    let o = gepdem(&["reproduce", "--quick", "--experiments", exp.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_refused(&o, &["manifest.toml"], &out);

    // An engine this build does not have.
    let out = tmp.path().join("engine");
    let o = gepdem(&["reproduce", "--quick", "--engine", "liggghts", "--out", out.to_str().unwrap()]);
    assert_refused(&o, &["--engine liggghts", "apt-get install"], &out);
}

#[test]
fn a_folder_made_with_other_settings_is_not_mixed_with_a_new_run() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let record = serde_json::json!({
        "settings": { "quick": true, "engine": "native", "experiments": null }, "gepdem_version": "0.1.0",
    });
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("reproduce.json"), record.to_string()).unwrap();
    let o = gepdem(&["reproduce", "--out", out.to_str().unwrap()]);
    assert_refused(&o, &["made with --quick --engine native", "the full budget", "another --out"], &out);
}

#[test]
fn targets_from_experiments_are_the_calibration_specimens_mean_properties() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = tmp.path().join("twin");
    let made = common::cheap_twin(&exp, "");
    assert!(made.status.success(), "{}", stderr(&made));
    let loaded = gepdem::experiments::load(&exp).unwrap();
    let targets = gepdem::reproduce::targets_from(&loaded).unwrap();
    // The twin's specimens are the base model on other packings with 1 % noise,
    // so their mean properties lie near the model's own on one more packing.
    let model = gepdem::config::load(Some(&exp.join("model.toml")), &[]).unwrap().parameters;
    let ut = common::run("ut", &model, 1);
    let bulk = targets.bulk.expect("the twin has a UT test");
    for (name, value) in &bulk {
        let own = ut.properties[name].unwrap();
        assert!((value / own - 1.0).abs() < 0.15, "{name}: {value} from the specimens, {own} from the model");
    }
    // The shear test is held out, so only G_IC, from the normal test, is a target.
    let inter = common::run("interlaminar", &model, 1);
    assert_eq!(targets.fracture.len(), 1, "{:?}", targets.fracture);
    assert_eq!(targets.fracture[0].0, gepdem::reproduce::plan::FRACTURE_PROPERTIES[0]);
    for (name, value) in &targets.fracture {
        let own = inter.properties[name].unwrap();
        assert!((value / own - 1.0).abs() < 0.15, "{name}: {value} from the specimens, {own} from the model");
    }
}

/// A soft adhesive's UT as a testing machine writes it (load in N against
/// crosshead displacement in mm, 10 mm × 2 mm over a 50 mm gauge), loaded to
/// ε = 1 without failing: σ = E·ε·(1 − 0.3ε) with E = `modulus_mpa`.
fn soft_ut_csv(modulus_mpa: f64) -> String {
    let mut s = String::from("time_s,displacement_mm,load_n\n");
    for k in 0..=100 {
        let strain = k as f64 * 0.01;
        let stress = modulus_mpa * strain * (1.0 - 0.3 * strain);
        s.push_str(&format!("{},{},{}\n", k as f64, strain * 50.0, stress * 20.0));
    }
    s
}

#[test]
fn another_adhesive_calibrates_from_raw_lab_curves_with_its_own_base_model_and_a_derived_box() {
    let tmp = tempfile::tempdir().unwrap();
    let lab = tmp.path().join("lab");
    std::fs::create_dir_all(&lab).unwrap();
    // Three specimens of a tape about 13 times softer than Teroson MS 9399; a
    // faster test held out, so it must not move the target.
    for (k, e) in [0.145, 0.15, 0.155].iter().enumerate() {
        std::fs::write(lab.join(format!("ut_{k}.csv")), soft_ut_csv(*e)).unwrap();
    }
    std::fs::write(lab.join("ut_fast.csv"), soft_ut_csv(0.3)).unwrap();
    std::fs::write(
        lab.join("manifest.toml"),
        r#"
description = "a soft tape, synthetic"
[tests.ut]
test = "ut"
role = "calibration"
loading_rate_m_s = 5e-4
specimens = ["ut_0.csv", "ut_1.csv", "ut_2.csv"]
specimen = { width_mm = 10.0, thickness_mm = 2.0, gauge_length_mm = 50.0 }

[tests.ut_fast]
test = "ut"
role = "held_out"
loading_rate_m_s = 5e-3
specimens = ["ut_fast.csv"]
specimen = { width_mm = 10.0, thickness_mm = 2.0, gauge_length_mm = 50.0 }
"#,
    )
    .unwrap();
    let base = tmp.path().join("base.toml");
    std::fs::write(&base, "[material]\ndensity_kg_m3 = 1000.0\n[joint]\nadhesive_thickness_mm = 1.0\n").unwrap();
    let out = tmp.path().join("run");
    let run = gepdem(&[
        "reproduce",
        "--quick",
        "--experiments",
        lab.to_str().unwrap(),
        "--params",
        base.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "reproduce failed:\n{}", stderr(&run));
    // E_s = σ(0.1)/0.1 = 0.97·E: the calibration target is the calibration specimens' mean, alone.
    let targets = std::fs::read_to_string(out.join("04_bulk_calibration/targets.toml")).unwrap();
    let target: toml::Value = toml::from_str(&targets).unwrap();
    let es = target["targets"]["secant_modulus_mpa"].as_float().unwrap();
    assert!((es - 0.97 * 0.15).abs() < 1e-6, "{targets}");
    assert!(target["targets"].get("tensile_strength_mpa").is_none(), "no specimen failed: {targets}");
    // The box was derived from the base model's own UT, and said so.
    let design = std::fs::read_to_string(out.join("01_bulk_campaign/designs.toml")).unwrap();
    assert!(design.contains("Derived from the lab"), "{design}");
    let base_run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("01_bulk_campaign/base_ut/result.json")).unwrap())
            .unwrap();
    assert_eq!(
        base_run["parameters"]["material"]["density_kg_m3"].as_f64(),
        Some(1000.0),
        "the base model was not used"
    );
    // The calibrated model meets the lab's E_s, and keeps the base model's density.
    let calibration: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("04_bulk_calibration/calibration/calibration.json")).unwrap(),
    )
    .unwrap();
    let achieved = calibration["achieved"]["secant_modulus_mpa"].as_f64().unwrap();
    assert!((achieved / es - 1.0).abs() < 0.05, "E_s {achieved} against the lab's {es}");
    let calibrated = std::fs::read_to_string(out.join("07_interlaminar_calibration/calibration/params.toml")).unwrap();
    assert!(calibrated.contains("density_kg_m3 = 1000.0"), "{calibrated}");
    // The report sets both lab tests beside the model, and its prose comes from this run.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("id=\"lab-tests\""), "no lab-test section");
    assert!(html.contains("ut_fast: reduced lab properties"), "the held-out test is not shown");
    assert!(html.contains("no normal or shear test to calibrate on"), "the interlaminar stage's choice is not said");
    assert!(html.contains("Derived from the lab"), "the box used is not said");
}
