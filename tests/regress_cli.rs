//! `gepdem regress` end to end on the 300-sample bulk campaign (docs/bulk300),
//! its determinism across thread counts, and its refusal of bad data.

mod common;

use std::path::Path;
use std::process::{Command, Output};

const BULK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/bulk300/dataset.csv");

fn regress(data: &Path, target: &str, out: &Path, extra: &[&str]) -> Output {
    Command::new(common::gepdem_bin())
        .args(["regress", "--data"])
        .arg(data)
        .args(["--target", target, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("gepdem runs")
}

fn model(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("model.json")).unwrap()).unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
}

/// The paper's bar (§3.2): validation R² ≥ 0.92 for tensile strength and
/// secant modulus. Peak strain is printed, not asserted (the paper's own is scattered).
#[test]
fn bulk_models_reach_the_papers_validation_r2_and_write_every_output() {
    let tmp = tempfile::tempdir().unwrap();
    for target in ["tensile_strength_mpa", "secant_modulus_mpa", "peak_strain"] {
        let out = tmp.path().join(target);
        let o = regress(Path::new(BULK), target, &out, &["--preset", "thorough", "--generations", "400"]);
        ok(&o);
        let m = model(&out);
        let r2 = m["r2_validation"].as_f64().unwrap();
        eprintln!("{target}: validation R² {r2:.4}, {}", m["expression"]);
        assert!(m["rmse_validation"].as_f64().unwrap() > 0.0);
        assert!(m["complexity"].as_u64().unwrap() >= 3);
        // Three ways: the validation rows neither trained nor chose the model.
        let rows = |k: &str| m[k].as_u64().unwrap();
        assert_eq!(rows("rows_train") + rows("rows_selection") + rows("rows_validation"), 300);
        assert_eq!(rows("rows_train"), 200);
        assert!(m["split"].as_str().unwrap().contains("three-way"), "{}", m["split"]);
        if target != "peak_strain" {
            assert!(r2 >= 0.92, "{target}: validation R² {r2}");
        }
        for file in [
            "formula.txt",
            "formula.tex",
            "formula.py",
            "formula.rs",
            "pareto.csv",
            "parity_train.svg",
            "parity_validation.svg",
        ] {
            assert!(out.join(file).is_file(), "{file} missing");
        }
        // The Pareto front is non-dominated: complexity rises while selection RMSE falls.
        let front = std::fs::read_to_string(out.join("pareto.csv")).unwrap();
        let rows: Vec<(u64, f64)> = front
            .lines()
            .skip(1)
            .map(|l| {
                let c: Vec<&str> = l.splitn(6, ',').collect();
                (c[0].parse().unwrap(), c[3].parse().unwrap())
            })
            .collect();
        assert!(rows.len() >= 2);
        assert!(rows.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 < w[0].1), "{front}");
    }
}

#[test]
fn the_same_seed_gives_the_same_model_on_one_and_two_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |threads: &str| {
        let out = tmp.path().join(threads);
        let o = Command::new(common::gepdem_bin())
            .env("RAYON_NUM_THREADS", threads)
            .args(["regress", "--data", BULK, "--target", "secant_modulus_mpa", "--preset", "thorough"])
            .args(["--generations", "60", "--runs", "4", "--seed", "9", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        ok(&o);
        let mut m = model(&out);
        // Wall time differs; everything else must not.
        m["search"]["seconds"] = serde_json::Value::Null;
        m["search"]["node_evaluations_per_second"] = serde_json::Value::Null;
        m
    };
    assert_eq!(run("1"), run("2"));
}

fn expect_input_error(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_data_is_refused_with_the_file_and_the_row_or_column() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let write = |name: &str, text: &str| {
        let p = tmp.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let rows: String = (0..10).map(|i| format!("{},{},{}\n", i, 2 * i + 1, i * i)).collect();
    let good = write("good.csv", &format!("a,b,y\n{rows}"));

    let o = regress(&good, "stress_mpa", &out, &[]);
    expect_input_error(&o, &["good.csv", "no column `stress_mpa`", "a, b, y"]);

    let o = regress(&good, "y", &out, &["--inputs", "a,c"]);
    expect_input_error(&o, &["good.csv", "no column `c`"]);

    let nan = write("nan.csv", &format!("a,b,y\n{rows}3,NaN,9\n"));
    let o = regress(&nan, "y", &out, &[]);
    expect_input_error(&o, &["nan.csv:12", "data row 11", "column `b`", "`NaN`"]);

    let constant: String = (0..10).map(|i| format!("{},4,{}\n", i, i * i)).collect();
    let constant = write("constant.csv", &format!("a,b,y\n{constant}"));
    let o = regress(&constant, "y", &out, &[]);
    expect_input_error(&o, &["constant.csv", "column `b` is constant (4)"]);

    let o = regress(&good, "y", &out, &["--preset", "fastest"]);
    expect_input_error(&o, &["unknown preset `fastest`", "paper, thorough"]);
    assert!(!out.join("model.json").exists(), "nothing is written for bad input");
}
