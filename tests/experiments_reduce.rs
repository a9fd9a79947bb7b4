//! `gepdem experiments reduce` on lab curves as a testing machine writes
//! them: load in newtons against displacement in millimetres, the specimen's
//! dimensions in the manifest. Each curve is made from a closed-form
//! specimen whose properties are known, and each malformed folder must be
//! refused with its file, line and key, leaving nothing written.

mod common;

use std::path::Path;
use std::process::Output;

use gepdem::reduction::cbbm::{crack_length_correction, ISOTROPIC_POISSON};

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).unwrap();
}

fn reduce(dir: &Path, out: &Path) -> Output {
    std::process::Command::new(common::gepdem_bin())
        .args(["experiments", "reduce", "--experiments"])
        .arg(dir)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// An aluminium DCB (E = 70 GPa, h = 3 mm, b = 25 mm, a₀ = 50 mm) that
/// follows corrected beam theory: linear to the load at which G = G_c, then
/// a crack that grows at G = G_c. Load in N against displacement in mm.
fn dcb_csv(gc_n_per_mm: f64) -> String {
    let (e, h, b, a0) = (70e9, 3e-3, 25e-3, 50e-3);
    let g = e / (2.0 * (1.0 + ISOTROPIC_POISSON));
    let delta = crack_length_correction(e, e, g, h);
    let compliance = |a: f64| 8.0 * (a + delta).powi(3) / (e * h.powi(3)) + 12.0 * (a + delta) / (5.0 * g * h);
    let load_at =
        |a: f64| (gc_n_per_mm * 1e3 / (12.0 * (a + delta).powi(2) / (e * h.powi(3)) + 6.0 / (5.0 * g * h))).sqrt();
    let mut s = String::from("# a synthetic DCB, as an Instron would export it\ntime_s,displacement_mm,load_n\n");
    let p0 = load_at(a0);
    let mut t = 0.0;
    for k in 0..=40 {
        let p = p0 * k as f64 / 40.0;
        s.push_str(&format!("{t:.2},{:.6},{:.5}\n", p * compliance(a0) * 1e3, p * b));
        t += 1.0;
    }
    for k in 1..=60 {
        let a = a0 + k as f64 * 0.5e-3;
        let p = load_at(a);
        s.push_str(&format!("{t:.2},{:.6},{:.5}\n", p * compliance(a) * 1e3, p * b));
        t += 1.0;
    }
    s
}

const DCB_MANIFEST: &str = r#"
[tests.dcb_lab]
test = "dcb"
role = "calibration"
loading_rate_m_s = 1e-5
specimens = ["dcb_1.csv", "dcb_2.csv"]

[tests.dcb_lab.specimen]
arm_thickness_mm = 3.0
width_mm = 25.0
initial_crack_mm = 50.0
"#;

fn dcb_dir() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    write(tmp.path(), "manifest.toml", DCB_MANIFEST);
    write(tmp.path(), "dcb_1.csv", &dcb_csv(2.0));
    write(tmp.path(), "dcb_2.csv", &dcb_csv(2.2));
    tmp
}

#[test]
fn a_lab_dcb_with_only_its_manifest_keys_reduces_to_its_fracture_energy() {
    let tmp = dcb_dir();
    let out = tmp.path().join("reduced");
    let run = reduce(tmp.path(), &out);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("reduce.json")).unwrap()).unwrap();
    let test = &doc["tests"][0];
    for (k, expected) in [2.0, 2.2].iter().enumerate() {
        let props = &test["specimens"][k]["properties"];
        let g = props["fracture_energy_n_per_mm"].as_f64().unwrap();
        assert!((g / expected - 1.0).abs() < 0.01, "specimen {k}: G {g} N/mm against {expected}");
        // E_f is fitted from the initial compliance, since no modulus was given.
        let ef = props["flexural_modulus_gpa"].as_f64().unwrap();
        assert!((ef / 70.0 - 1.0).abs() < 0.01, "E_f {ef} GPa");
    }
    let summary = &test["summary"]["fracture_energy_n_per_mm"];
    assert!((summary["mean"].as_f64().unwrap() - 2.1).abs() < 0.02);
    assert_eq!(summary["unit"], "N/mm");
    let notes = test["specimens"][0]["notes"].as_array().unwrap();
    assert!(notes.iter().any(|n| n.as_str().unwrap().contains("mean of G over")), "{notes:?}");
    let csv = std::fs::read_to_string(out.join("properties.csv")).unwrap();
    assert!(csv.starts_with("test,test_type,role,specimen,property,unit,value"));
    assert!(csv.contains("dcb_lab,dcb,calibration,dcb_1.csv,fracture_energy_n_per_mm,N/mm,"));
    for plot in ["dcb_lab_recorded.svg", "dcb_lab_r_curve.svg"] {
        assert!(std::fs::read_to_string(out.join(plot)).unwrap().contains("<svg"), "{plot}");
    }
    assert!(!out.join(".reduce.partial").exists());
}

/// A UT specimen 5 mm × 2 mm over a 20 mm gauge, bilinear to 3 MPa at ε = 0.6.
fn ut_csv(extensometer: bool) -> String {
    let mut s = String::from(if extensometer { "displacement_mm,strain,load_n\n" } else { "displacement_mm,load_n\n" });
    for k in 0..=80 {
        let strain = k as f64 * 0.01;
        let stress = if strain <= 0.6 { 5.0 * strain } else { 3.0 - 10.0 * (strain - 0.6) };
        // The crosshead moves 1.25× the gauge's strain (the grips' compliance).
        let displacement = 1.25 * strain * 20.0;
        let load = stress * 10.0;
        if extensometer {
            s.push_str(&format!("{displacement},{strain},{load}\n"));
        } else {
            s.push_str(&format!("{displacement},{load}\n"));
        }
    }
    s
}

#[test]
fn a_lab_ut_becomes_stress_and_strain_from_its_dimensions_or_its_extensometer() {
    let tmp = tempfile::tempdir().unwrap();
    write(
        tmp.path(),
        "manifest.toml",
        r#"
[tests.ut_crosshead]
test = "ut"
role = "calibration"
loading_rate_m_s = 1e-4
specimens = ["ut_1.csv"]
specimen = { width_mm = 5.0, thickness_mm = 2.0, gauge_length_mm = 20.0 }

[tests.ut_extensometer]
test = "ut"
role = "calibration"
loading_rate_m_s = 1e-4
specimens = ["ut_2.csv"]
specimen = { width_mm = 5.0, thickness_mm = 2.0 }
"#,
    );
    write(tmp.path(), "ut_1.csv", &ut_csv(false));
    write(tmp.path(), "ut_2.csv", &ut_csv(true));
    let out = tmp.path().join("reduced");
    let run = reduce(tmp.path(), &out);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("reduce.json")).unwrap()).unwrap();
    let props = |t: usize| doc["tests"][t]["specimens"][0]["properties"].clone();
    let (crosshead, extensometer) = (props(0), props(1));
    for p in [&crosshead, &extensometer] {
        assert!((p["tensile_strength_mpa"].as_f64().unwrap() - 3.0).abs() < 1e-9);
    }
    // The extensometer reads the gauge itself; the crosshead reads 1.25× as much strain.
    assert!((extensometer["peak_strain"].as_f64().unwrap() - 0.6).abs() < 1e-9);
    assert!((crosshead["peak_strain"].as_f64().unwrap() - 0.75).abs() < 1e-9);
    assert!((extensometer["secant_modulus_mpa"].as_f64().unwrap() - 5.0).abs() < 1e-9);
    let notes = doc["tests"][0]["specimens"][0]["notes"].to_string();
    assert!(notes.contains("gauge length"), "{notes}");
}

/// The CSV with `f` applied to its last (load) column.
fn map_load(csv: &str, f: impl Fn(f64) -> f64) -> String {
    csv.lines()
        .map(|l| match l.rsplit_once(',').map(|(head, v)| (head, v.parse::<f64>())) {
            Some((head, Ok(v))) => format!("{head},{}\n", f(v)),
            _ => format!("{l}\n"),
        })
        .collect()
}

/// Breaks the DCB folder with `edit`, expects exit status 2 with every one of
/// `expected` in the message, and no output written.
fn refused(edit: impl Fn(&Path), expected: &[&str]) {
    let tmp = dcb_dir();
    edit(tmp.path());
    let out = tmp.path().join("reduced");
    let run = reduce(tmp.path(), &out);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    for e in expected {
        assert!(err.contains(e), "`{err}` does not name `{e}`");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.join("reduce.json").exists() && !out.join("properties.csv").exists(), "half-written output");
}

#[test]
fn bad_lab_data_is_refused_with_file_line_and_key() {
    // A dimension the reduction needs.
    refused(
        |d| write(d, "manifest.toml", &DCB_MANIFEST.replace("initial_crack_mm = 50.0\n", "")),
        &["manifest.toml:8", "[tests.dcb_lab]", "initial_crack_mm", "dcb_1.csv"],
    );
    // The width that turns newtons into load per width.
    refused(
        |d| write(d, "manifest.toml", &DCB_MANIFEST.replace("width_mm = 25.0\n", "")),
        &["manifest.toml:8", "width_mm", "dcb_1.csv"],
    );
    // A key no DCB has.
    refused(
        |d| {
            write(
                d,
                "manifest.toml",
                &DCB_MANIFEST.replace("width_mm = 25.0", "width_mm = 25.0\ngauge_length_mm = 3.0"),
            )
        },
        &["manifest.toml:8", "gauge_length_mm", "arm_thickness_mm"],
    );
    // Kilonewtons written as newtons: the arms would carry hundreds of GPa.
    refused(|d| write(d, "dcb_2.csv", &map_load(&dcb_csv(2.0), |p| p * 1000.0)), &["dcb_2.csv:43", "load_n", "GPa"]);
    // Compression written as positive.
    refused(|d| write(d, "dcb_1.csv", &map_load(&dcb_csv(2.0), |p| -p)), &["dcb_1.csv", "load_n", "negative"]);
    // The displacement goes back on a monotonic test (file line 31).
    refused(
        |d| {
            let mut lines: Vec<String> = dcb_csv(2.0).lines().map(str::to_string).collect();
            lines[30] = "29.00,0.0001,1.0".into();
            write(d, "dcb_1.csv", &(lines.join("\n") + "\n"))
        },
        &["dcb_1.csv:31", "displacement_mm", "goes back"],
    );
    // A row that is not comma-separated.
    refused(
        |d| write(d, "dcb_2.csv", "displacement_mm,load_n\n0.0,0.0\n0.1 10.0\n"),
        &["dcb_2.csv:3", "1 fields", "header has 2"],
    );
    // An empty file.
    refused(|d| write(d, "dcb_2.csv", ""), &["dcb_2.csv", "empty"]);
    refused(|d| write(d, "dcb_2.csv", "\n  \n# only a comment\n"), &["dcb_2.csv", "empty"]);
}

#[test]
fn the_reference_enf_reduces_from_the_cli_near_the_reference_plateau() {
    // Xavier et al.'s ENF from data/reference/cbbm, with only its manifest keys
    // and the shear modulus the reference example gives.
    let tmp = tempfile::tempdir().unwrap();
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/reference/cbbm/xavier_enf.csv");
    let text = std::fs::read_to_string(source).unwrap();
    let mut csv = String::from("displacement_mm,load_n\n");
    let mut reference = Vec::new();
    for l in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
        csv.push_str(&format!("{},{}\n", v[0], v[1]));
        reference.push(v);
    }
    write(tmp.path(), "enf_1.csv", &csv);
    write(
        tmp.path(),
        "manifest.toml",
        r#"
[tests.enf]
test = "enf"
role = "calibration"
loading_rate_m_s = 1e-5
specimens = ["enf_1.csv"]
specimen = { arm_thickness_mm = 10.0, width_mm = 20.0, initial_crack_mm = 162.0, half_span_mm = 115.0, adherend_shear_modulus_gpa = 1.12 }
"#,
    );
    let out = tmp.path().join("reduced");
    let run = reduce(tmp.path(), &out);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("reduce.json")).unwrap()).unwrap();
    let g = doc["tests"][0]["specimens"][0]["properties"]["fracture_energy_n_per_mm"].as_f64().unwrap();
    let peak_k = reference.iter().enumerate().max_by(|a, b| a.1[1].total_cmp(&b.1[1])).unwrap().0;
    let plateau: Vec<f64> =
        reference[peak_k..].iter().filter(|r| r[1] >= 0.5 * reference[peak_k][1]).map(|r| r[3]).collect();
    let theirs = plateau.iter().sum::<f64>() / plateau.len() as f64;
    // The reference takes C0 from its first 25 rows, gepdem from 10–50 % of the peak load.
    eprintln!("ENF from the CLI: {g:.4} N/mm against the reference plateau {theirs:.4}");
    assert!((g / theirs - 1.0).abs() < 0.03, "{g} against {theirs}");
}
