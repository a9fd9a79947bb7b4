//! Runs a plan's stages as child `gepdem` processes, records which are done,
//! and resumes at the first that is not. Each stage writes `stage.json` when
//! all its steps succeeded; each step leaves a marker too, so a rerun of an
//! interrupted stage skips the steps that finished.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::plan::{self, Invocation, Settings, Stage, Step};
use crate::output;
use crate::runs::fingerprint;

/// Problems found before any work starts.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error("--out {path}: {reason}")]
    Unwritable { path: PathBuf, reason: String },
    #[error("{path} is corrupt ({reason}); delete it (or its stage folder) and run again to redo that stage")]
    Corrupt { path: PathBuf, reason: String },
    #[error(
        "{out} holds a run made with {made}, but this run asks for {asked}; use another --out, or delete {out} to start over"
    )]
    OtherSettings { out: PathBuf, made: String, asked: String },
}

#[derive(Serialize, Deserialize)]
struct RunRecord {
    settings: Settings,
    gepdem_version: String,
}

#[derive(Serialize, Deserialize)]
pub struct StageRecord {
    pub stage: String,
    pub status: String,
    pub fingerprint: String,
    pub wall_s: f64,
    #[serde(default)]
    pub notes: Vec<String>,
}

fn describe(s: &Settings) -> String {
    let mut d = format!("{} --engine {}", if s.quick { "--quick" } else { "the full budget" }, s.engine);
    for (flag, value) in [("--experiments", &s.experiments), ("--params", &s.params), ("--design-file", &s.design_file)]
    {
        if let Some(v) = value {
            d.push_str(&format!(" {flag} {}", v.display()));
        }
    }
    d
}

/// The fingerprint a finished stage records: its steps, so a changed plan is noticed.
pub fn fingerprint_of(stage: &Stage) -> String {
    fingerprint(&format!("{:?}", stage.steps))
}

fn step_marker(out: &Path, stage: &Stage, index: usize) -> PathBuf {
    out.join(stage.folder).join(".steps").join(format!("{index}.json"))
}

/// Checks `out` is writable, was made with the same settings, and that no
/// finished stage is damaged. Returns the index of the first unfinished stage.
pub fn prepare(out: &Path, settings: &Settings, stages: &[Stage]) -> Result<usize, PrepareError> {
    let unwritable = |reason: String| PrepareError::Unwritable { path: out.to_path_buf(), reason };
    std::fs::create_dir_all(out).map_err(|e| unwritable(format!("cannot create it: {e}")))?;
    let probe = out.join(".write-test");
    std::fs::write(&probe, b"").map_err(|e| unwritable(format!("cannot write in it: {e}")))?;
    let _ = std::fs::remove_file(&probe);

    let record_path = out.join("reproduce.json");
    if let Ok(text) = std::fs::read_to_string(&record_path) {
        let made: RunRecord = serde_json::from_str(&text)
            .map_err(|e| PrepareError::Corrupt { path: record_path.clone(), reason: e.to_string() })?;
        if &made.settings != settings {
            return Err(PrepareError::OtherSettings {
                out: out.to_path_buf(),
                made: describe(&made.settings),
                asked: describe(settings),
            });
        }
    }
    let mut first_unfinished = stages.len();
    for (i, stage) in stages.iter().enumerate() {
        match read_stage_record(out, stage)? {
            Some(_) => {}
            None => first_unfinished = first_unfinished.min(i),
        }
    }
    Ok(first_unfinished)
}

/// The stage's record if it is done and intact; None if it has not finished.
fn read_stage_record(out: &Path, stage: &Stage) -> Result<Option<StageRecord>, PrepareError> {
    let path = out.join(stage.folder).join("stage.json");
    let Ok(text) = std::fs::read_to_string(&path) else { return Ok(None) };
    let corrupt = |reason: String| PrepareError::Corrupt { path: path.clone(), reason };
    let record: StageRecord = serde_json::from_str(&text).map_err(|e| corrupt(e.to_string()))?;
    if record.status != "done" {
        return Err(corrupt(format!("status `{}`, expected `done`", record.status)));
    }
    if record.fingerprint != fingerprint_of(stage) {
        return Err(corrupt("it was made by other settings or another gepdem version".into()));
    }
    for output in &stage.outputs {
        let file = out.join(output);
        let text = std::fs::read_to_string(&file).map_err(|_| {
            corrupt(format!("the stage is marked done but {} is missing or unreadable", file.display()))
        })?;
        let damaged = match file.extension().and_then(|e| e.to_str()) {
            Some("json") => serde_json::from_str::<serde_json::Value>(&text).err().map(|e| e.to_string()),
            Some("toml") => toml::from_str::<toml::Value>(&text).err().map(|e| e.to_string()),
            _ => text.is_empty().then(|| "empty".to_string()),
        };
        if let Some(reason) = damaged {
            return Err(PrepareError::Corrupt { path: file, reason });
        }
    }
    Ok(Some(record))
}

/// What happened to the stages of one run.
pub struct Outcome {
    pub resumed_at: usize,
    pub ran: Vec<(String, f64)>,
}

pub struct Runner<'a> {
    pub out: &'a Path,
    pub exe: &'a Path,
    pub jobs: usize,
    pub settings: &'a Settings,
    pub report: &'a (dyn Fn(&Path) -> anyhow::Result<()> + Sync),
}

fn clock(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{}:{:02}", s / 60, s % 60)
}

impl Runner<'_> {
    pub fn run(&self, stages: &[Stage]) -> anyhow::Result<Outcome> {
        let start = prepare(self.out, self.settings, stages)?;
        output::write_json(
            &self.out.join("reproduce.json"),
            &json!({ "settings": self.settings, "gepdem_version": env!("CARGO_PKG_VERSION") }),
        )?;
        let n = stages.len();
        if start == n {
            println!("every stage in {} is done; nothing to run", self.out.display());
            return Ok(Outcome { resumed_at: n, ran: Vec::new() });
        }
        if start > 0 {
            println!(
                "resuming at stage {}/{n} ({}): stages 1–{start} are done in {}",
                start + 1,
                stages[start].title,
                self.out.display()
            );
        }
        // The first unfinished stage, and the stages that run beside it, keep
        // their partial work (finished steps and runs); every later stage read
        // what those are about to rewrite, so whatever it holds is stale and goes.
        for later in &stages[plan::group_end(stages, start)..] {
            let dir = self.out.join(later.folder);
            if dir.exists() {
                std::fs::remove_dir_all(&dir).with_context(|| format!("cannot clear the stale {}", dir.display()))?;
            }
        }
        let bar = ProgressBar::new_spinner();
        bar.set_style(ProgressStyle::with_template("{spinner} {msg}").expect("valid template"));
        bar.enable_steady_tick(Duration::from_millis(500));
        let run_start = Instant::now();
        let (mut spent, mut nominal_done) = (0.0f64, 0.0f64);
        let mut ran = Vec::new();
        let mut first = start;
        while first < n {
            let end = plan::group_end(stages, first);
            let group_start = Instant::now();
            let speed = if nominal_done > 0.0 { (spent / nominal_done).clamp(0.3, 5.0) } else { 1.0 };
            let group_nominal = stages[first..end].iter().map(|s| s.nominal_s).fold(0.0, f64::max);
            let remaining_after: f64 = stages[end..].iter().map(|s| s.nominal_s).sum::<f64>() * speed;
            // Where each stage of the group is: shown together on one line.
            let at: Vec<std::sync::Mutex<Option<usize>>> = (first..end).map(|_| std::sync::Mutex::new(None)).collect();
            let show = || {
                let running: Vec<String> = (first..end)
                    .filter_map(|i| {
                        let step = (*at[i - first].lock().expect("progress lock"))?;
                        Some(format!("{}/{n} {} · step {}/{}", i + 1, stages[i].title, step + 1, stages[i].steps.len()))
                    })
                    .collect();
                let eta = (group_nominal * speed - group_start.elapsed().as_secs_f64()).max(0.0) + remaining_after;
                bar.set_message(format!(
                    "stage {} · elapsed {} · ETA {}",
                    running.join(" | "),
                    clock(run_start.elapsed().as_secs_f64()),
                    clock(eta)
                ));
            };
            // A stage of the group that finished before an interruption is
            // kept as it is (every later group was cleared above).
            let mut to_run = Vec::new();
            for (i, stage) in stages.iter().enumerate().take(end).skip(first) {
                if read_stage_record(self.out, stage)?.is_none() {
                    to_run.push(i);
                }
            }
            let results: Vec<anyhow::Result<f64>> = std::thread::scope(|scope| {
                let handles: Vec<_> = to_run
                    .iter()
                    .map(|&i| {
                        let (show, at, bar) = (&show, &at[i - first], &bar);
                        scope.spawn(move || -> anyhow::Result<f64> {
                            let on_step = |step: usize| {
                                *at.lock().expect("progress lock") = Some(step);
                                show();
                            };
                            let outcome = self.run_stage(i, n, &stages[i], &on_step, show);
                            *at.lock().expect("progress lock") = None;
                            let (wall, notes) = outcome?;
                            bar.suspend(|| {
                                println!(
                                    "done stage {}/{n} {} ({wall:.1} s){}",
                                    i + 1,
                                    stages[i].title,
                                    note_suffix(&notes)
                                )
                            });
                            Ok(wall)
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a stage's thread panicked"))))
                    .collect()
            });
            // Every stage of the group has finished or failed: the first
            // failure is reported, after the others kept what they finished.
            for (&i, r) in to_run.iter().zip(results) {
                ran.push((stages[i].folder.to_string(), r?));
            }
            spent += group_start.elapsed().as_secs_f64();
            nominal_done += group_nominal;
            first = end;
        }
        bar.finish_and_clear();
        println!(
            "finished in {:.1} s; report: {}",
            run_start.elapsed().as_secs_f64(),
            self.out.join("report.html").display()
        );
        Ok(Outcome { resumed_at: start, ran })
    }

    /// Runs the steps of stage `i` that have not finished and writes its
    /// record; returns its wall time and notes.
    fn run_stage(
        &self,
        i: usize,
        n: usize,
        stage: &Stage,
        on_step: &dyn Fn(usize),
        tick: &dyn Fn(),
    ) -> anyhow::Result<(f64, Vec<String>)> {
        let stage_start = Instant::now();
        let dir = self.out.join(stage.folder);
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut notes = Vec::new();
        for (k, step) in stage.steps.iter().enumerate() {
            on_step(k);
            let marker = step_marker(self.out, stage, k);
            let step_print = fingerprint(&format!("{step:?}"));
            let done = std::fs::read_to_string(&marker)
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .filter(|v| v["fingerprint"] == step_print);
            if let Some(v) = done {
                if let Some(note) = v["note"].as_str() {
                    notes.push(note.to_string());
                }
                continue;
            }
            let note = self
                .step(stage, k, step, tick)
                .with_context(|| format!("stage {}/{n} ({}) failed", i + 1, stage.title))?;
            if let Some(n) = &note {
                notes.push(n.clone());
            }
            if let Some(parent) = marker.parent() {
                std::fs::create_dir_all(parent)?;
            }
            output::write_json(&marker, &json!({ "fingerprint": step_print, "note": note }))?;
        }
        let wall = stage_start.elapsed().as_secs_f64();
        let record = StageRecord {
            stage: stage.folder.into(),
            status: "done".into(),
            fingerprint: fingerprint_of(stage),
            wall_s: wall,
            notes: notes.clone(),
        };
        output::write_json(&dir.join("stage.json"), &serde_json::to_value(&record)?)?;
        Ok((wall, notes))
    }

    /// Runs one step; returns a note for the stage record (which alternative was kept, a miss).
    fn step(&self, stage: &Stage, k: usize, step: &Step, tick: &dyn Fn()) -> anyhow::Result<Option<String>> {
        let logs = self.out.join(stage.folder).join("logs");
        std::fs::create_dir_all(&logs)?;
        let log = |j: usize| logs.join(format!("step{k}_{j}.txt"));
        match step {
            Step::Run(inv) => {
                self.spawn_all(&[inv.clone()], &[log(0)], tick, &|_| {})?.remove(0).into_result()?;
                Ok(None)
            }
            Step::Parallel(invs) => {
                // Each run that finishes is marked at once, so an interrupted
                // step redoes only the runs that had not finished.
                let marker = |j: usize| self.out.join(stage.folder).join(".steps").join(format!("{k}_{j}.json"));
                let print = |inv: &Invocation| fingerprint(&format!("{inv:?}"));
                let pending: Vec<usize> = (0..invs.len())
                    .filter(|&j| {
                        let done = std::fs::read_to_string(marker(j)).ok();
                        done.as_deref() != Some(print(&invs[j]).as_str())
                    })
                    .collect();
                let todo: Vec<Invocation> = pending.iter().map(|&j| invs[j].clone()).collect();
                let files: Vec<PathBuf> = pending.iter().map(|&j| log(j)).collect();
                let on_done = |i: usize| {
                    let j = pending[i];
                    if let Some(parent) = marker(j).parent() {
                        let _ = std::fs::create_dir_all(parent);
                    }
                    let _ = output::write_atomic(&marker(j), print(&invs[j]).as_bytes());
                };
                for r in self.spawn_all(&todo, &files, tick, &on_done)? {
                    r.into_result()?;
                }
                Ok(None)
            }
            Step::FirstOf { alternatives, output } => {
                let mut last = None;
                for (j, (inv, what)) in alternatives.iter().enumerate() {
                    let r = self.spawn_all(&[inv.clone()], &[log(j)], tick, &|_| {})?.remove(0);
                    if r.status == Some(0) {
                        return Ok(Some(if j == 0 {
                            format!("calibrated to {what}")
                        } else {
                            format!("calibrated to {what} (the earlier targets were out of the models' reach)")
                        }));
                    }
                    last = Some((r, what.clone()));
                }
                let (r, what) = last.expect("at least one alternative");
                if self.out.join(output).exists() && r.status == Some(1) {
                    Ok(Some(format!("calibrated to {what}, but the DE run missed the tolerance: {}", r.tail_line())))
                } else {
                    Err(r.into_result().expect_err("a failed alternative"))
                }
            }
            Step::Write { path, text } => {
                output::write_atomic(&self.out.join(path), text.as_bytes())?;
                Ok(None)
            }
            Step::TargetsFromRun { result, properties, comment, path } => {
                let file = self.out.join(result);
                let text = std::fs::read_to_string(&file).with_context(|| format!("cannot read {}", file.display()))?;
                let value: serde_json::Value =
                    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", file.display()))?;
                let mut toml = format!("# {comment}\n[targets]\n");
                for p in properties {
                    let v = value["properties"][p]
                        .as_f64()
                        .with_context(|| format!("{} has no property `{p}`", file.display()))?;
                    toml.push_str(&format!("{p} = {v}\n"));
                }
                output::write_atomic(&self.out.join(path), toml.as_bytes())?;
                Ok(None)
            }
            Step::Copy { from, to } => {
                let (from, to) = (self.out.join(from), self.out.join(to));
                if let Some(dir) = to.parent() {
                    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
                }
                let bytes = std::fs::read(&from).with_context(|| format!("cannot read {}", from.display()))?;
                output::write_atomic(&to, &bytes)?;
                Ok(None)
            }
            Step::DesignFromRun { result, design, targets, rmin_range_mm, path } => {
                let file = self.out.join(result);
                let text = std::fs::read_to_string(&file).with_context(|| format!("cannot read {}", file.display()))?;
                let value: serde_json::Value =
                    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", file.display()))?;
                let base = |k: &str| value["properties"][k].as_f64();
                let toml = plan::derived_design(design, *rmin_range_mm, &base, targets)
                    .map_err(|e| anyhow::anyhow!("cannot derive the {design} box from {}: {e}", file.display()))?;
                output::write_atomic(&self.out.join(path), toml.as_bytes())?;
                Ok(None)
            }
            Step::Report => {
                (self.report)(self.out)?;
                Ok(None)
            }
        }
    }

    /// Runs the invocations, `jobs` at a time, each logging to its file;
    /// `on_success(j)` as soon as invocation j exits with status 0.
    fn spawn_all(
        &self,
        invs: &[Invocation],
        logs: &[PathBuf],
        tick: &dyn Fn(),
        on_success: &dyn Fn(usize),
    ) -> anyhow::Result<Vec<Finished>> {
        let mut results: Vec<Option<Finished>> = (0..invs.len()).map(|_| None).collect();
        let mut running: Vec<(usize, std::process::Child)> = Vec::new();
        let mut next = 0;
        let mut last_tick = Instant::now();
        while next < invs.len() || !running.is_empty() {
            while next < invs.len() && running.len() < self.jobs.max(1) {
                let inv = &invs[next];
                let mut args = inv.args.clone();
                if let Some((when, flag)) = &inv.resume {
                    if self.out.join(when).exists() {
                        args.push(flag.clone());
                    }
                }
                let file = std::fs::File::create(&logs[next])
                    .with_context(|| format!("cannot create {}", logs[next].display()))?;
                let child = Command::new(self.exe)
                    .args(&args)
                    .current_dir(self.out)
                    .stdin(Stdio::null())
                    .stdout(file.try_clone()?)
                    .stderr(file)
                    .spawn()
                    .with_context(|| format!("cannot start {}", self.exe.display()))?;
                running.push((next, child));
                next += 1;
            }
            // A short poll: a stage's runs are many and short in the quick
            // budget, and a core idles for as long as a finished run goes unseen.
            std::thread::sleep(Duration::from_millis(5));
            if last_tick.elapsed() >= Duration::from_millis(100) {
                tick();
                last_tick = Instant::now();
            }
            let mut still = Vec::new();
            for (j, mut child) in running {
                match child.try_wait()? {
                    Some(status) => {
                        if status.success() {
                            on_success(j);
                        }
                        results[j] =
                            Some(Finished { args: invs[j].args.clone(), status: status.code(), log: logs[j].clone() })
                    }
                    None => still.push((j, child)),
                }
            }
            running = still;
        }
        Ok(results.into_iter().map(|r| r.expect("every child finished")).collect())
    }
}

fn note_suffix(notes: &[String]) -> String {
    if notes.is_empty() {
        String::new()
    } else {
        format!(": {}", notes.join("; "))
    }
}

struct Finished {
    args: Vec<String>,
    status: Option<i32>,
    log: PathBuf,
}

impl Finished {
    fn tail(&self, lines: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let all: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }
    fn tail_line(&self) -> String {
        self.tail(1)
    }
    fn into_result(self) -> anyhow::Result<()> {
        if self.status == Some(0) {
            return Ok(());
        }
        let code = self.status.map_or("a signal".to_string(), |c| format!("exit status {c}"));
        Err(anyhow::anyhow!(
            "`gepdem {}` ended with {code}; the end of its log ({}):\n{}",
            self.args.join(" "),
            self.log.display(),
            self.tail(12)
        ))
    }
}
