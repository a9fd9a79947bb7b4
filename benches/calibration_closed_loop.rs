//! The DE-verified calibration loop on parameter sets it has never seen:
//! five drawn at run time inside Table 2 (the bulk design's box; r_min and
//! α_a held at Table 4, since the refinement never moves packing
//! parameters), each made into targets by a DE run on packing seed 77,
//! which verification does not use (it runs seeds 1, 2, 3), then calibrated
//! by `gepdem calibrate --verify` on the docs' thorough SR models.
//!
//! `cargo bench --bench calibration_closed_loop [-- --draw-seed S]` (about
//! ten minutes on two cores). Prints the draw seed first, then per set the
//! targets, what the best run achieved (mean ± the seed scatter of the
//! mean), whether every property lands within max(3 %, twice that scatter),
//! whether the best run is at least as good as the first, and the parameters
//! the targets do not pin.

use std::path::PathBuf;
use std::process::Command;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TARGETS: [&str; 3] = ["tensile_strength_mpa", "peak_strain", "secant_modulus_mpa"];
const DRAWS: usize = 5;
const TARGET_SEED: &str = "77";

fn gepdem(args: &[String]) -> Result<String, String> {
    let bin = std::env::var("GEPDEM_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_gepdem").to_string());
    let out = Command::new(bin).args(args).output().map_err(|e| e.to_string())?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).to_string())
    } else {
        Err(format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
    }
}

fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_default()).unwrap_or(serde_json::Value::Null)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let draw_seed: u64 = flag("--draw-seed").and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_secs() % 1_000_000)
    });
    println!("draw seed {draw_seed} (repeat with -- --draw-seed {draw_seed}); targets on packing seed {TARGET_SEED}");
    let root =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/calibration-closed-loop").join(draw_seed.to_string());
    let models = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/gep-bulk/thorough");
    let design = gepdem::campaign::design("bulk", None).expect("the bulk design");
    let mut rng = ChaCha8Rng::seed_from_u64(draw_seed);
    let (mut met, mut never_worse) = (0, 0);
    for k in 0..DRAWS {
        let dir = root.join(format!("set_{k}"));
        let drawn: Vec<(String, f64)> = design
            .parameters
            .iter()
            .filter(|p| !gepdem::config::PACKING_PARAMETERS.contains(&p.key.as_str()))
            .map(|p| (p.key.clone(), (rng.random_range(p.min..=p.max) * 1e4).round() / 1e4))
            .collect();
        let mut sim: Vec<String> =
            ["simulate", "--test", "ut", "--seed", TARGET_SEED, "--out"].map(String::from).to_vec();
        sim.push(dir.join("truth").display().to_string());
        for (key, v) in &drawn {
            sim.extend(["--set".into(), format!("{key}={v}")]);
        }
        if let Err(e) = gepdem(&sim) {
            println!("set {k}: the target run failed: {e}");
            continue;
        }
        let truth = read_json(&dir.join("truth").join("result.json"));
        let lines: Vec<String> =
            TARGETS.iter().filter_map(|t| truth["properties"][t].as_f64().map(|v| format!("{t} = {v}"))).collect();
        let targets = dir.join("targets.toml");
        let _ = std::fs::write(&targets, format!("[targets]\n{}\n", lines.join("\n")));
        let out = dir.join("calibration");
        let calibrate: Vec<String> = [
            "calibrate",
            "--targets",
            &targets.display().to_string(),
            "--models",
            &models.display().to_string(),
            "--verify",
            "--out",
            &out.display().to_string(),
        ]
        .map(String::from)
        .to_vec();
        let result = gepdem(&calibrate);
        let c = read_json(&out.join("calibration.json"));
        let runs = c["verification_runs"].as_array().cloned().unwrap_or_default();
        let misfit = |r: &serde_json::Value| r["misfit"].as_f64().unwrap_or(f64::INFINITY);
        let best = runs.iter().map(misfit).fold(f64::INFINITY, f64::min);
        let not_worse = runs.first().is_some_and(|f| best <= misfit(f));
        let within = c["verified"] == true;
        met += within as usize;
        never_worse += not_worse as usize;
        let drawn_text: Vec<String> = drawn.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!("\nset {k}: {}", drawn_text.join(", "));
        for t in TARGETS {
            println!(
                "  {t:<22} target {:>9.4}  achieved {:>9.4} ± {:.4}  miss {:>+6.2} %  allowed {:.2} %",
                truth["properties"][t].as_f64().unwrap_or(f64::NAN),
                c["achieved"][t].as_f64().unwrap_or(f64::NAN),
                c["achieved_scatter_of_mean"][t].as_f64().unwrap_or(f64::NAN),
                100.0 * c["relative_error"][t].as_f64().unwrap_or(f64::NAN),
                100.0 * c["allowed_relative_error"][t].as_f64().unwrap_or(f64::NAN)
            );
        }
        let loose: Vec<String> = c["identifiability"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter(|i| i["pinned"] == false)
                    .map(|i| {
                        format!(
                            "{} ({:.0} % of its range)",
                            i["parameter"].as_str().unwrap_or("?"),
                            100.0 * i["share_of_range"].as_f64().unwrap_or(0.0)
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        println!(
            "  {} DE runs; every property within its allowance: {within}; best run no worse than the first: {not_worse}; not pinned: {}{}",
            runs.len(),
            if loose.is_empty() { "none".into() } else { loose.join(", ") },
            if result.is_err() { " (calibrate exited non-zero)" } else { "" }
        );
    }
    println!("\ndraw seed {draw_seed}: {met}/{DRAWS} sets with every property within max(3 %, 2 × the seed scatter of the mean); {never_worse}/{DRAWS} never worse than their first run");
}
