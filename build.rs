// The engine features (lammps, liggghts) wire their native libraries in here.
// A default build needs nothing beyond cargo: it only records the git revision for result.json.
fn main() {
    let rev = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=GEPDEM_GIT_REV={rev}");
    println!("cargo:rerun-if-changed=.git/HEAD");
}
