//! Everything that touches files: result.json, curve.csv, SVG plots, VTK.
//! Writes go to a temporary file first and are renamed into place, so an
//! interrupted run never leaves a half-written result that looks finished.

pub mod html;
pub mod plot;
pub mod vtk;

use std::io::Write;
use std::path::Path;

use anyhow::Context;

use crate::virtual_tests::Curve;

pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    // A name of its own per writer: two threads (or processes) may write the
    // same file at once, e.g. one cached run needed by two jobs.
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = path.with_extension(format!(
        "{}.{}-{n}.partial",
        path.extension().and_then(|e| e.to_str()).unwrap_or("tmp"),
        std::process::id()
    ));
    let mut f = std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    f.write_all(bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    f.sync_all().ok();
    std::fs::rename(&tmp, path).with_context(|| format!("cannot move {} into place", path.display()))?;
    Ok(())
}

pub fn curve_csv(curve: &Curve) -> String {
    let mut s = curve.headers.join(",");
    s.push('\n');
    for row in &curve.rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

pub fn write_json(path: &Path, value: &serde_json::Value) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
