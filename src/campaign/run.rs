//! Running a campaign: samples in parallel, each appended to `dataset.csv` as
//! it finishes (one write of one whole line), with its own `result.json`.
//! The data set is the commit log: a sample is done once its line is there,
//! so `--resume` after Ctrl-C or kill -9 redoes nothing and loses nothing.

use std::collections::BTreeSet;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

use super::{Design, Row, Sample, Shard};
use crate::config;
use crate::effects::EffectSet;
use crate::engine::EngineOptions;
use crate::output;
use crate::runs::{RunKey, RunStore};
use crate::virtual_tests;

/// What defines a campaign; stored as `campaign.json` and checked on resume and merge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub design_name: String,
    pub design: Design,
    pub samples: usize,
    pub seed: u64,
    pub shard: Shard,
    pub engine: String,
    /// The base parameter file and overrides every sample starts from.
    pub params_file: Option<PathBuf>,
    pub set: Vec<String>,
    pub properties: Vec<String>,
}

pub struct Progress {
    pub done: usize,
    pub failed: usize,
    pub total: usize,
}

#[derive(Debug, Default)]
pub struct Summary {
    pub ran: usize,
    pub failed: usize,
    pub already_done: usize,
}

pub const DATASET: &str = "dataset.csv";
pub const MANIFEST: &str = "campaign.json";

fn read_manifest(dir: &Path) -> anyhow::Result<Manifest> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("malformed campaign manifest {}", path.display()))
}

/// Complete data-set lines (a line cut short by a kill has no newline yet), header excluded.
fn complete_rows(path: &Path) -> anyhow::Result<Vec<String>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines: Vec<&str> = text.split_inclusive('\n').filter(|l| l.ends_with('\n')).collect();
    if !lines.is_empty() {
        lines.remove(0);
    }
    Ok(lines.into_iter().map(|l| l.trim_end().to_string()).collect())
}

fn write_sorted(path: &Path, header: &str, rows: &mut Vec<String>) -> anyhow::Result<()> {
    rows.sort_by_key(|r| Row::sample_of(r).unwrap_or(usize::MAX));
    let mut text = format!("{header}\n");
    for r in rows.iter() {
        text.push_str(r);
        text.push('\n');
    }
    output::write_atomic(path, text.as_bytes())
}

/// Runs (or resumes) the shard of the campaign described by `manifest` in `out`.
pub fn run(
    manifest: &Manifest,
    out: &Path,
    resume: bool,
    workers: usize,
    on_progress: &(dyn Fn(Progress) + Sync),
) -> anyhow::Result<Summary> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let header = super::header(&manifest.design, &manifest.properties);
    let dataset = out.join(DATASET);
    if out.join(MANIFEST).exists() {
        if !resume {
            bail!("{} already holds a campaign: add --resume to continue it, or choose another --out", out.display());
        }
        let stored = read_manifest(out)?;
        if &stored != manifest {
            bail!(
                "--resume: {} was started with different settings (design, samples, seed, shard, engine or parameters); \
                 rerun with the same ones",
                out.join(MANIFEST).display()
            );
        }
    } else {
        output::write_json(&out.join(MANIFEST), &serde_json::to_value(manifest)?)?;
    }
    let mut rows = if dataset.exists() { complete_rows(&dataset)? } else { Vec::new() };
    // Rewriting drops a line that a kill cut short; its sample runs again.
    write_sorted(&dataset, &header, &mut rows)?;
    let done: BTreeSet<usize> = rows.iter().filter_map(|r| Row::sample_of(r)).collect();
    let all = super::samples(&manifest.design, manifest.samples, manifest.seed);
    let owned: Vec<&Sample> = all.iter().filter(|s| manifest.shard.owns(s.index)).collect();
    let mut pending: Vec<&Sample> = owned.iter().copied().filter(|s| !done.contains(&s.index)).collect();
    // The costliest first, so that the last runs on the cores are short ones
    // and no core waits long for the others; the data set is sorted at the end.
    pending.sort_by(|a, b| b.relative_cost().total_cmp(&a.relative_cost()).then(a.index.cmp(&b.index)));
    let already_done = owned.len() - pending.len();
    virtual_tests::create(&manifest.design.test).with_context(|| {
        format!("design `{}` runs the virtual test `{}`", manifest.design_name, manifest.design.test)
    })?;

    let runs = RunStore::open(&out.join("samples"))?;
    let file = Mutex::new(OpenOptions::new().append(true).open(&dataset)?);
    let next = AtomicUsize::new(0);
    let (finished, failed) = (AtomicUsize::new(already_done), AtomicUsize::new(0));
    let run_one = |sample: &Sample| -> anyhow::Result<()> {
        let row = run_sample(manifest, &runs, sample);
        if !row.ok {
            failed.fetch_add(1, Ordering::SeqCst);
        }
        let line = format!("{}\n", row.to_csv());
        {
            let mut f = file.lock().expect("dataset lock");
            // One write of one whole line: an interrupt leaves whole lines or a cut-off last one.
            f.write_all(line.as_bytes())?;
            f.sync_data()?;
        }
        let done = finished.fetch_add(1, Ordering::SeqCst) + 1;
        on_progress(Progress { done, failed: failed.load(Ordering::SeqCst), total: owned.len() });
        Ok(())
    };
    let results: Vec<anyhow::Result<()>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers.max(1))
            .map(|_| {
                scope.spawn(|| -> anyhow::Result<()> {
                    while let Some(sample) = pending.get(next.fetch_add(1, Ordering::SeqCst)) {
                        run_one(sample)?;
                    }
                    Ok(())
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("campaign worker")).collect()
    });
    for r in results {
        r?;
    }
    let mut rows = complete_rows(&dataset)?;
    write_sorted(&dataset, &header, &mut rows)?;
    Ok(Summary { ran: pending.len(), failed: failed.load(Ordering::SeqCst), already_done })
}

/// Runs one sample; a failure (bad parameters, an unstable run) becomes a
/// failed row. Its properties are kept in the samples' run store as well as in
/// its line of the data set, so a sample that finished just before a kill
/// (its line not yet written) is read back on resume, not run again.
fn run_sample(manifest: &Manifest, runs: &RunStore, sample: &Sample) -> Row {
    let label = format!("{:05}", sample.index);
    let dir = runs.dir().join(&label);
    let attempt = || -> anyhow::Result<Vec<Option<f64>>> {
        let mut set = manifest.set.clone();
        set.extend(sample.overrides());
        let loaded = config::load(manifest.params_file.as_deref(), &set)?;
        let key =
            RunKey::new(&manifest.design.test, &manifest.engine, &loaded.parameters, &EffectSet::none(), sample.seed);
        let kept = runs.get_or_run(&label, &key, || {
            let options = EngineOptions { threads: Some(1), workdir: Some(dir.join("engine")), mpi_ranks: None };
            let outcome = virtual_tests::run_quietly(
                &manifest.design.test,
                &manifest.engine,
                &options,
                &loaded.parameters,
                sample.seed,
            )?;
            std::fs::create_dir_all(&dir)?;
            output::write_json(
                &dir.join("result.json"),
                &serde_json::json!({
                    "sample": sample.index,
                    "seed": sample.seed,
                    "values": sample.values,
                    "engine": manifest.engine,
                    "parameters": loaded.parameters,
                    "stepping": outcome.stepping,
                    "quasi_static": outcome.quasi_static,
                    "run": outcome.run,
                    "properties": outcome.properties_json(),
                }),
            )?;
            output::write_atomic(&dir.join("curve.csv"), output::curve_csv(&outcome.curve).as_bytes())?;
            Ok(manifest.properties.iter().map(|p| outcome.properties.get(p).copied().flatten()).collect())
        })?;
        Ok(kept.value)
    };
    let values = sample.values.iter().map(|(_, v)| *v).collect();
    match attempt() {
        Ok(properties) => {
            Row { sample: sample.index, seed: sample.seed, values, ok: true, properties, reason: String::new() }
        }
        Err(e) => Row {
            sample: sample.index,
            seed: sample.seed,
            values,
            ok: false,
            properties: vec![None; manifest.properties.len()],
            reason: format!("{e:#}"),
        },
    }
}

/// Joins shard directories into `out`: same campaign, every shard once, every sample once.
pub fn merge(shards: &[PathBuf], out: &Path) -> anyhow::Result<usize> {
    let manifests: Vec<Manifest> = shards.iter().map(|d| read_manifest(d)).collect::<anyhow::Result<_>>()?;
    let first = manifests.first().context("campaign merge needs at least one shard directory")?;
    let count = first.shard.count;
    let mut seen = BTreeSet::new();
    for (m, dir) in manifests.iter().zip(shards) {
        let same = Manifest { shard: first.shard, ..m.clone() } == *first;
        if !same || m.shard.count != count {
            bail!("{} belongs to a different campaign than {}", dir.display(), shards[0].display());
        }
        if !seen.insert(m.shard.index) {
            bail!("shard {}/{count} is given twice ({})", m.shard.index, dir.display());
        }
    }
    let missing: Vec<usize> = (1..=count).filter(|i| !seen.contains(i)).collect();
    if !missing.is_empty() {
        bail!("shards {missing:?} of {count} are missing");
    }
    let mut rows = Vec::new();
    for dir in shards {
        rows.extend(complete_rows(&dir.join(DATASET))?);
        let samples = dir.join("samples");
        if samples.exists() {
            copy_dir(&samples, &out.join("samples"))?;
        }
    }
    let indices: BTreeSet<usize> = rows.iter().filter_map(|r| Row::sample_of(r)).collect();
    let absent: Vec<usize> = (0..first.samples).filter(|k| !indices.contains(k)).collect();
    if !absent.is_empty() || indices.len() != rows.len() {
        bail!("the shards do not hold every sample exactly once (missing: {absent:?}); resume the unfinished shards first");
    }
    std::fs::create_dir_all(out)?;
    let whole = Manifest { shard: Shard::WHOLE, ..first.clone() };
    output::write_json(&out.join(MANIFEST), &serde_json::to_value(&whole)?)?;
    write_sorted(&out.join(DATASET), &super::header(&first.design, &first.properties), &mut rows)?;
    Ok(rows.len())
}

fn copy_dir(from: &Path, to: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), target)?;
        }
    }
    Ok(())
}
