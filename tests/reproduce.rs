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
