//! The gap diagnosis on the LAMMPS engine: a twin made on the native engine,
//! diagnosed blind on LAMMPS, must give the same verdict and magnitude as
//! on native (the engines agree to the crosscheck tolerances, and the
//! diagnosis only sees the engine through its runner).
#![cfg(feature = "lammps")]

mod common;

use std::process::Command;

fn gepdem(args: &[&str]) -> std::process::Output {
    Command::new(common::gepdem_bin()).args(args).output().unwrap()
}

#[test]
fn a_native_twin_diagnosed_on_lammps_names_the_withheld_effect() {
    let tmp = tempfile::tempdir().unwrap();
    let (exp, out) = (tmp.path().join("twin"), tmp.path().join("diagnosis"));
    let twin = common::cheap_twin(&exp, "interface_degradation=0.5");
    assert!(twin.status.success(), "{}", String::from_utf8_lossy(&twin.stderr));
    let d = gepdem(&[
        "diagnose",
        "--experiments",
        exp.to_str().unwrap(),
        "--engine",
        "lammps",
        "--seeds",
        "1,2",
        "--no-recalibration",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(d.status.success(), "{}", String::from_utf8_lossy(&d.stderr));
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagnosis.json")).unwrap()).unwrap();
    assert_eq!(d["engine"], "lammps");
    assert_eq!(d["verdict"], "interface_degradation", "{}", d["summary"]);
    let value = d["ranking"][0]["parameters"]["interface_strength_factor"].as_f64().unwrap();
    assert!((value / 0.5 - 1.0).abs() < 0.25, "recovered {value} on LAMMPS, withheld 0.5");
    assert!(d["ranking"][0]["held_out_gap_closed_fraction"].as_f64().unwrap() >= 0.7, "{}", d["summary"]);
}
