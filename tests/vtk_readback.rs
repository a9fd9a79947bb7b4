//! VTK output read back by VTK itself (Debian's python3-vtk9), the reader ParaView uses.

mod common;

use std::process::Command;

#[test]
fn vtk_frames_read_back_with_the_fields_a_paraview_user_needs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = Command::new(common::gepdem_bin())
        .args(["simulate", "--vtk", "--frames", "4", "--out", out])
        .args(["--set", "length_mm=6", "--set", "width_mm=2", "--set", "gauge_length_mm=3", "--set", "max_strain=0.4"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("result.json")).unwrap()).unwrap();
    let particles = result["particles"].as_u64().unwrap();
    let bonds = result["bonds"].as_u64().unwrap();

    let read = Command::new("/usr/bin/python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/vtk_readback.py"))
        .arg(dir.path().join("vtk"))
        .output()
        .expect("python3 with python3-vtk9 (apt-get install python3-vtk9)");
    assert!(read.status.success(), "VTK reader failed: {}", String::from_utf8_lossy(&read.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();

    let frames = summary["particles"].as_array().unwrap();
    assert!(frames.len() >= 4, "the initial frame, periodic ones and the final one, got {}", frames.len());
    let times: Vec<f64> = frames.iter().map(|f| f["time_s"].as_f64().unwrap()).collect();
    assert!(times.windows(2).all(|w| w[1] > w[0]), "frame times must increase: {times:?}");
    let end = result["run"]["simulated_time_s"].as_f64().unwrap();
    assert!((times.last().unwrap() - end).abs() <= 1e-9 * end, "last frame at {times:?}, run ended at {end}");
    let rmin = 0.1e-3;
    for f in frames {
        assert_eq!(f["points"].as_u64(), Some(particles));
        assert_eq!(f["verts"].as_u64(), Some(particles));
        let a = &f["arrays"];
        assert_eq!(a["velocity_m_s"]["components"], 3);
        assert_eq!(a["force_n"]["components"], 3);
        assert!(a["radius_m"]["min"].as_f64().unwrap() >= rmin * (1.0 - 1e-9));
        assert!(a["radius_m"]["max"].as_f64().unwrap() <= 1.33 * rmin * (1.0 + 1e-9));
        assert!(a["damage"]["min"].as_f64().unwrap() >= 0.0 && a["damage"]["max"].as_f64().unwrap() <= 1.0);
        assert!(a["group"]["max"].as_f64().unwrap() >= 1.0, "grips and gauges are marked");
    }
    // The specimen lengthens between the first and the last frame.
    let span = |f: &serde_json::Value| f["x_range_m"][1].as_f64().unwrap() - f["x_range_m"][0].as_f64().unwrap();
    let (first, last) = (span(&frames[0]), span(frames.last().unwrap()));
    assert!(last > first * 1.2, "x span {first} → {last}");

    for f in summary["bonds"].as_array().unwrap() {
        assert_eq!(f["lines"].as_u64(), Some(bonds));
        let state = &f["arrays"]["state"];
        assert!(state["min"].as_f64().unwrap() >= 0.0 && state["max"].as_f64().unwrap() <= 2.0);
        assert_eq!(f["arrays"]["normal_stress_pa"]["tuples"].as_u64(), Some(bonds));
    }
}
