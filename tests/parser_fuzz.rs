//! The manifest and specimen-CSV parsers fed arbitrary input: raw bytes, and
//! near-valid files (real headers and keys, random cells, dimensions and
//! lines) that reach the conversion and the checks behind the parsing. The
//! loader must answer every one with a result or an error, never a panic.
//!
//! CI runs one round of each (proptest's default case count). A long run:
//! `GEPDEM_FUZZ_SECONDS=600 cargo test --release --test parser_fuzz`.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

fn seconds() -> u64 {
    std::env::var("GEPDEM_FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(0)
}

/// Runs `strategy` through `check` in rounds until the time budget is spent (one round at least).
fn fuzz<S: Strategy>(name: &str, strategy: S, check: impl Fn(S::Value) + Clone)
where
    S::Value: std::fmt::Debug,
{
    let started = std::time::Instant::now();
    let mut rounds = 0u64;
    loop {
        let mut runner = TestRunner::new(Config { failure_persistence: None, ..Config::default() });
        let check = check.clone();
        runner
            .run(&strategy, move |v| {
                check(v);
                Ok(())
            })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        rounds += 1;
        if started.elapsed().as_secs() >= seconds() {
            break;
        }
    }
    eprintln!(
        "{name}: {rounds} rounds of {} cases in {:.1} s",
        Config::default().cases,
        started.elapsed().as_secs_f64()
    );
}

/// Loads a folder made of `manifest` and `files`; a panic fails the case.
fn load(manifest: &[u8], files: &[(&str, Vec<u8>)]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("manifest.toml"), manifest).unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let _ = gepdem::experiments::load(dir.path());
    let _ = gepdem::experiments::load_curve(&dir.path().join("a.csv"));
    // A folder that loads must also reduce (or refuse to) without a panic.
    if let Ok(e) = gepdem::experiments::load(dir.path()) {
        for t in &e.tests {
            let _ = gepdem::reduction::lab::reduce(t);
        }
    }
}

const MANIFEST_OK: &str =
    "[tests.t]\ntest = \"dcb\"\nrole = \"calibration\"\nloading_rate_m_s = 0.1\nspecimens = [\"a.csv\"]\n";

#[test]
fn arbitrary_bytes_never_panic_the_parsers() {
    fuzz(
        "bytes",
        (prop::collection::vec(any::<u8>(), 0..600), prop::collection::vec(any::<u8>(), 0..600)),
        |(m, c)| {
            load(&m, &[("a.csv", c.clone())]);
            load(MANIFEST_OK.as_bytes(), &[("a.csv", c)]);
        },
    );
}

fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        (-1e3f64..1e3).prop_map(|v| format!("{v:.4}")),
        Just(String::new()),
        Just("nan".to_string()),
        Just("1e400".to_string()),
        Just("\"3.0\"".to_string()),
        "[ -~]{0,6}",
    ]
}

fn header() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "displacement_mm",
        "strain",
        "strain_percent",
        "load_n",
        "load_kn",
        "load_n_per_mm",
        "stress_mpa",
        "time_s",
        "opening_mm",
        "separation_mm",
        "traction_mpa",
        "colour",
        "",
    ])
    .prop_map(str::to_string)
}

fn dimension() -> impl Strategy<Value = String> {
    (
        prop::sample::select(vec![
            "width_mm",
            "thickness_mm",
            "gauge_length_mm",
            "arm_thickness_mm",
            "initial_crack_mm",
            "half_span_mm",
            "overlap_mm",
            "bonded_area_mm2",
            "adherend_modulus_gpa",
            "adherend_shear_modulus_gpa",
            "unknown_mm",
        ]),
        prop_oneof![(-10.0f64..100.0).prop_map(|v| v.to_string()), Just("nan".to_string()), Just("\"x\"".into())],
    )
        .prop_map(|(k, v)| format!("{k} = {v}"))
}

#[test]
fn near_valid_folders_never_panic_the_loader_or_the_reduction() {
    let strategy = (
        prop::sample::select(vec!["ut", "dcb", "enf", "slj", "normal", "shear", "interlaminar", "bogus"]),
        prop::sample::select(vec!["calibration", "held_out", "validation"]),
        prop::sample::select(vec!["monotonic", "cyclic"]),
        prop::collection::vec(dimension(), 0..6),
        prop::collection::vec(header(), 0..4),
        prop::collection::vec(prop::collection::vec(cell(), 0..5), 0..40),
    );
    fuzz("near-valid", strategy, |(test, role, loading, dims, headers, rows)| {
        let manifest = format!(
            "[tests.t]\ntest = \"{test}\"\nrole = \"{role}\"\nloading_rate_m_s = 0.1\nloading = \"{loading}\"\nspecimens = [\"a.csv\"]\n\n[tests.t.specimen]\n{}\n",
            dims.join("\n")
        );
        let mut csv = headers.join(",");
        csv.push('\n');
        for r in &rows {
            csv.push_str(&r.join(","));
            csv.push('\n');
        }
        load(manifest.as_bytes(), &[("a.csv", csv.into_bytes())]);
    });
}

#[test]
fn valid_curves_with_random_numbers_never_panic_the_reduction() {
    // Well-formed files, so every case reaches the conversion and the reduction.
    let strategy = (
        prop::sample::select(vec!["ut", "dcb", "enf", "slj", "normal", "shear"]),
        prop::collection::vec((0.0f64..10.0, -5.0f64..500.0), 10..80),
        prop::bool::ANY,
    );
    fuzz("valid-shape", strategy, |(test, mut points, sorted)| {
        if sorted {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let manifest = format!(
            "[tests.t]\ntest = \"{test}\"\nrole = \"calibration\"\nloading_rate_m_s = 0.1\nloading = \"cyclic\"\nspecimens = [\"a.csv\"]\nspecimen = {{ {} }}\n",
            match test {
                "ut" => "width_mm = 5.0, thickness_mm = 2.0, gauge_length_mm = 20.0",
                "dcb" => "arm_thickness_mm = 3.0, width_mm = 25.0, initial_crack_mm = 50.0",
                "enf" => "arm_thickness_mm = 3.0, width_mm = 25.0, initial_crack_mm = 30.0, half_span_mm = 50.0",
                "slj" => "overlap_mm = 12.5, width_mm = 25.0, adherend_thickness_mm = 2.0, adhesive_thickness_mm = 0.5",
                _ => "bonded_area_mm2 = 100.0, adhesive_thickness_mm = 0.5",
            }
        );
        let mut csv = String::from("displacement_mm,load_n\n");
        for (x, y) in &points {
            csv.push_str(&format!("{x},{y}\n"));
        }
        load(manifest.as_bytes(), &[("a.csv", csv.into_bytes())]);
    });
}
