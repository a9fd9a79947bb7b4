//! `--engine lammps`: the scene and protocol run on Debian's liblammps, with
//! gepdem's own bond style and damping fix (gepdem_styles.cpp) calling the
//! native soft-bond law.
//!
//! LAMMPS here is built without exceptions: any LAMMPS error exits the
//! process. So LAMMPS runs in a worker: this binary, started as
//! `gepdem lammps-worker JOB.json`. The worker streams samples and frames as
//! JSON lines on stdout and reads "continue"/"stop" on stdin. When it dies,
//! the parent reports LAMMPS's own ERROR line from its log.
//!
//! Status: serial only (the contact history of never-bonded pairs is kept at
//! the lower-tag atom, which must be local). Bond events are seen at sample
//! steps, so `first_*_step` is exact only with `sample_every_steps = 1`.

mod worker;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde::{Deserialize, Serialize};

use super::{Control, Engine, EngineError, EngineOptions, Frame, Observer, Protocol, RunSummary, Sample};
use crate::scene::Scene;

pub use worker::{run_script, run_worker};

/// What the parent hands the worker.
#[derive(Serialize, Deserialize)]
pub struct Job {
    pub scene: Scene,
    pub protocol: Protocol,
    pub workdir: PathBuf,
}

/// One line of the worker's stdout.
#[derive(Serialize, Deserialize)]
pub enum Message {
    Sample(Sample),
    Frame(Frame),
    Done(RunSummary),
}

pub struct LammpsEngine {
    workdir: Option<PathBuf>,
}

pub fn create(options: &EngineOptions) -> anyhow::Result<Box<dyn Engine>> {
    Ok(Box::new(LammpsEngine { workdir: options.workdir.clone() }))
}

fn failed(message: impl Into<String>) -> EngineError {
    EngineError::Failed { engine: "lammps".into(), message: message.into() }
}

/// LAMMPS's first ERROR line (and the line after it) from its log.
pub fn error_from_log(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    let lines: Vec<&str> = text.lines().collect();
    let k = lines.iter().position(|l| l.trim_start().starts_with("ERROR"))?;
    Some(lines[k..(k + 2).min(lines.len())].join(" ").trim().to_string())
}

impl Engine for LammpsEngine {
    fn name(&self) -> &'static str {
        "lammps"
    }

    fn run(
        &mut self,
        scene: &Scene,
        protocol: &Protocol,
        observer: &mut dyn Observer,
    ) -> Result<RunSummary, EngineError> {
        let scratch;
        let workdir = match &self.workdir {
            Some(d) => d.clone(),
            None => {
                scratch = tempfile_dir()?;
                scratch.clone()
            }
        };
        std::fs::create_dir_all(&workdir).map_err(|e| failed(format!("cannot create {}: {e}", workdir.display())))?;
        let job_path = workdir.join("job.json");
        let job = Job { scene: scene.clone(), protocol: protocol.clone(), workdir: workdir.clone() };
        std::fs::write(&job_path, serde_json::to_vec(&job).map_err(|e| failed(e.to_string()))?)
            .map_err(|e| failed(format!("cannot write {}: {e}", job_path.display())))?;
        // The worker is this binary, unless GEPDEM_BIN names it (a test harness is not gepdem).
        let exe = match std::env::var_os("GEPDEM_BIN") {
            Some(bin) => PathBuf::from(bin),
            None => std::env::current_exe().map_err(|e| failed(format!("cannot find the gepdem binary: {e}")))?,
        };
        let mut child = Command::new(exe)
            .arg("lammps-worker")
            .arg(&job_path)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| failed(format!("cannot start the LAMMPS worker: {e}")))?;
        let mut to_worker = child.stdin.take().expect("piped stdin");
        let from_worker = BufReader::new(child.stdout.take().expect("piped stdout"));
        let mut summary = None;
        for line in from_worker.lines() {
            let Ok(line) = line else { break };
            if line.trim().is_empty() {
                continue;
            }
            let message: Message =
                serde_json::from_str(&line).map_err(|e| failed(format!("unreadable worker message ({e}): {line}")))?;
            match message {
                Message::Sample(s) => {
                    let reply = match observer.sample(&s) {
                        Control::Continue => "continue\n",
                        Control::Stop => "stop\n",
                    };
                    // A worker that already quit is reported below, from its exit status.
                    let _ = to_worker.write_all(reply.as_bytes()).and_then(|_| to_worker.flush());
                }
                Message::Frame(f) => observer.frame(&f).map_err(EngineError::Observer)?,
                Message::Done(s) => summary = Some(s),
            }
        }
        drop(to_worker);
        let output = child.wait_with_output().map_err(|e| failed(e.to_string()))?;
        match summary {
            Some(s) if output.status.success() => Ok(s),
            _ => {
                let stderr = String::from_utf8_lossy(&output.stderr).trim().to_string();
                let reason = error_from_log(&workdir.join("log.lammps"))
                    .or_else(|| (!stderr.is_empty()).then_some(stderr))
                    .unwrap_or_else(|| format!("the worker exited with {}", output.status));
                Err(failed(format!("{reason} (input and log in {})", workdir.display())))
            }
        }
    }
}

fn tempfile_dir() -> Result<PathBuf, EngineError> {
    let dir = std::env::temp_dir().join(format!("gepdem-lammps-{}-{}", std::process::id(), unique()));
    Ok(dir)
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::SeqCst)
}
