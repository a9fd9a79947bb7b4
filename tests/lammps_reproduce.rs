//! `gepdem reproduce --quick --engine lammps`: every stage's virtual
//! experiments on LAMMPS, and a report with the native run's structure that
//! says which engine produced it. Built only with `--features lammps`.
#![cfg(feature = "lammps")]

mod common;

#[test]
fn quick_reproduce_on_lammps_writes_the_same_report_structure() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let run = std::process::Command::new(common::gepdem_bin())
        .args(["reproduce", "--quick", "--engine", "lammps", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "reproduce on LAMMPS failed:\n{}", String::from_utf8_lossy(&run.stderr));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    common::assert_report_structure(&html, "lammps");
    assert!(html.matches("<figure>").count() >= 20);
    // The runs really were LAMMPS's: every validation result says so.
    for run in gepdem::reproduce::plan::VALIDATION_RUNS.map(|r| r.0) {
        let path = out.join(gepdem::reproduce::plan::VALIDATION).join(run).join("result.json");
        let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(result["engine"], "lammps", "{}", path.display());
    }
}
