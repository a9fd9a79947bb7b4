//! The experiment-data format (docs/experiments.md): loading, unit
//! conversion, the scatter band, and errors that name the file and line.

mod common;

use std::path::Path;

use gepdem::experiments::{self, Quantity, Role};

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).unwrap();
}

/// y = slope·x over 0..=1 (percent strain, kN) with `n` points.
fn linear_csv(slope: f64, n: usize) -> String {
    let mut s = String::from("time_s,strain_percent,load_kn\n");
    for k in 0..n {
        let x = k as f64 / (n - 1) as f64;
        s.push_str(&format!("{},{},{}\n", k as f64 * 0.1, 100.0 * x, slope * x));
    }
    s
}

const MANIFEST: &str = r#"
description = "synthetic"

[tests.ut]
test = "ut"
role = "calibration"
loading_rate_m_s = 0.1
geometry = { length_mm = 20.0 }
specimens = ["ut_1.csv", "ut_2.csv", "ut_3.csv"]

[tests.slj]
test = "slj"
role = "held_out"
loading_rate_m_s = 0.05
adherends = ["aluminium", "ppa"]
specimens = ["slj_1.csv"]
"#;

fn valid_dir() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    write(tmp.path(), "manifest.toml", MANIFEST);
    for (k, slope) in [1.0, 2.0, 3.0].iter().enumerate() {
        write(tmp.path(), &format!("ut_{}.csv", k + 1), &linear_csv(*slope, 21));
    }
    let mut slj = String::from("displacement_mm,load_n\n");
    for k in 0..12 {
        slj.push_str(&format!("{},{}\n", 0.1 * k as f64, 50.0 * k as f64));
    }
    write(tmp.path(), "slj_1.csv", &slj);
    tmp
}

#[test]
fn a_valid_folder_loads_with_roles_units_and_a_scatter_band() {
    let tmp = valid_dir();
    let e = experiments::load(tmp.path()).unwrap();
    assert_eq!(e.tests.len(), 2);
    assert_eq!(e.with_role(Role::Calibration).map(|t| t.name.as_str()).collect::<Vec<_>>(), ["ut"]);
    assert_eq!(e.with_role(Role::HeldOut).map(|t| t.name.as_str()).collect::<Vec<_>>(), ["slj"]);
    let ut = &e.tests.iter().find(|t| t.name == "ut").unwrap().curves;
    assert_eq!((ut[0].x_quantity, ut[0].y_quantity), (Quantity::Strain, Quantity::Load));
    // 100 % strain is 1.0; 3 kN is 3000 N.
    assert!((ut[2].x.last().unwrap() - 1.0).abs() < 1e-12 && (ut[2].y.last().unwrap() - 3000.0).abs() < 1e-9);
    assert_eq!(ut[0].time_s.as_ref().map(Vec::len), Some(21));
    let slj = &e.tests.iter().find(|t| t.name == "slj").unwrap().curves[0];
    assert_eq!(slj.x_quantity, Quantity::Displacement);
    assert!((slj.x[11] - 1.1e-3).abs() < 1e-12);
    // Slopes 1, 2, 3 kN: mean 2x, sample standard deviation 1x, band x..3x.
    let b = experiments::band(ut, 11).unwrap();
    for k in 0..11 {
        let x = b.x[k];
        assert!((b.mean[k] - 2000.0 * x).abs() < 1e-6, "{k}");
        assert!((b.std_dev[k] - 1000.0 * x).abs() < 1e-6, "{k}");
        assert!((b.min[k] - 1000.0 * x).abs() < 1e-6 && (b.max[k] - 3000.0 * x).abs() < 1e-6, "{k}");
    }
}

/// Breaks a valid folder with `edit`, then expects an error naming each of `expected`.
fn refused(edit: impl Fn(&Path), expected: &[&str]) {
    let tmp = valid_dir();
    edit(tmp.path());
    let err = experiments::load(tmp.path()).expect_err("the broken folder was accepted").to_string();
    for e in expected {
        assert!(err.contains(e), "`{err}` does not name `{e}`");
    }
}

#[test]
fn bad_folders_are_refused_with_file_line_and_column() {
    refused(|d| write(d, "ut_2.csv", "strain,colour\n0,1\n"), &["ut_2.csv:1", "colour"]);
    refused(
        |d| {
            let mut s = linear_csv(1.0, 21);
            s = s.replacen("0.4,20,0.2", "0.4,twenty,0.2", 1);
            write(d, "ut_1.csv", &s)
        },
        &["ut_1.csv:6", "strain_percent", "twenty"],
    );
    refused(|d| write(d, "ut_3.csv", &linear_csv(1.0, 5)), &["ut_3.csv", "5 data rows", "10"]);
    refused(|d| std::fs::remove_file(d.join("ut_3.csv")).unwrap(), &["ut_3.csv", "cannot read"]);
    refused(
        |d| write(d, "manifest.toml", &MANIFEST.replace("role = \"held_out\"", "role = \"held_out\"\ncolour = 3")),
        &["manifest.toml", "colour", "line"],
    );
    refused(
        |d| write(d, "manifest.toml", &MANIFEST.replace("test = \"slj\"", "test = \"peel\"")),
        &["[tests.slj]", "peel", "available"],
    );
    refused(|d| write(d, "manifest.toml", &MANIFEST.replace("\"ppa\"", "\"titanium\"")), &["[tests.slj]", "titanium"]);
    refused(
        |d| write(d, "manifest.toml", &MANIFEST.replace("loading_rate_m_s = 0.05", "loading_rate_m_s = -1")),
        &["loading_rate_m_s"],
    );
    refused(
        |d| {
            let s = linear_csv(1.0, 21).replacen("0.4,20", "0.05,20", 1);
            write(d, "ut_1.csv", &s)
        },
        &["ut_1.csv:6", "time_s", "backwards"],
    );
}

#[test]
fn the_diagnosis_checks_are_refused_with_file_and_line() {
    // An unknown test type names the manifest line of its table.
    refused(
        |d| write(d, "manifest.toml", &MANIFEST.replace("test = \"slj\"", "test = \"peel\"")),
        &["manifest.toml:11", "[tests.slj]", "peel"],
    );
    // Missing columns: no ordinate at all.
    refused(|d| write(d, "ut_1.csv", "time_s,strain_percent\n0,1\n"), &["ut_1.csv:1", "no ordinate"]);
    // Missing units: a bare `load` header.
    refused(|d| write(d, "ut_1.csv", "strain_percent,load\n0,1\n"), &["ut_1.csv:1", "`load`", "unit"]);
    // Displacement going back under monotonic loading (the default), at the line it does.
    let back = |d: &Path| {
        let s = linear_csv(1.0, 21).replacen("0.8,40,0.4", "0.8,10,0.4", 1);
        write(d, "ut_2.csv", &s)
    };
    refused(back, &["ut_2.csv:10", "strain_percent", "goes back", "monotonic"]);
    // The same file is fine once the test declares cyclic loading.
    let tmp = valid_dir();
    back(tmp.path());
    write(
        tmp.path(),
        "manifest.toml",
        &MANIFEST.replace("geometry = { length_mm = 20.0 }", "geometry = { length_mm = 20.0 }\nloading = \"cyclic\""),
    );
    experiments::load(tmp.path()).expect("cyclic loading may go back");
    // A held-out test with no calibration test at all.
    refused(
        |d| write(d, "manifest.toml", &MANIFEST.replace("role = \"calibration\"", "role = \"held_out\"")),
        &["manifest.toml:11", "role = \"held_out\"", "no test has role = \"calibration\""],
    );
}

#[test]
fn the_cli_checks_a_folder_and_fails_with_the_reason() {
    let tmp = valid_dir();
    let ok = std::process::Command::new(common::gepdem_bin())
        .args(["experiments", "--experiments"])
        .arg(tmp.path())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&ok.stdout);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(out.contains("2 tests") && out.contains("held_out") && out.contains("3 specimens"), "{out}");
    write(tmp.path(), "slj_1.csv", "displacement_mm,load_n\n0,x\n");
    let bad = std::process::Command::new(common::gepdem_bin())
        .args(["experiments", "--experiments"])
        .arg(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{err}");
    assert!(err.contains("slj_1.csv:2") && !err.contains("panicked"), "{err}");
}
