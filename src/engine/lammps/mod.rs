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
//! With `--mpi N` the worker runs under `mpirun -np N`: LAMMPS decomposes the
//! domain, every rank runs the worker, and rank 0 talks to the parent. Bond
//! events are seen at sample steps, so `first_*_step` is exact only with
//! `sample_every_steps = 1`.

mod job;
mod worker;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::interface::{Control, Engine, EngineError, EngineOptions, Observer, Protocol};
use super::records::{RunSummary, WorkerMessage as Message};
use crate::scene::Scene;
use native_dem::laws::BondLaw;

pub use job::{mpi_rank, Job};
pub use worker::{run_script, run_worker};

pub struct LammpsEngine {
    workdir: Option<PathBuf>,
    mpi_ranks: u32,
}

pub fn create(options: &EngineOptions) -> anyhow::Result<Box<dyn Engine>> {
    let mpi_ranks = options.mpi_ranks.unwrap_or(1);
    if mpi_ranks == 0 {
        anyhow::bail!("--mpi 0: give at least one MPI rank");
    }
    if mpi_ranks > 1 && Command::new("mpirun").arg("--version").output().is_err() {
        anyhow::bail!("--mpi {mpi_ranks}: `mpirun` is not on PATH; install Open MPI (apt-get install openmpi-bin)");
    }
    Ok(Box::new(LammpsEngine { workdir: options.workdir.clone(), mpi_ranks }))
}

/// The worker command: the gepdem binary itself, under `mpirun -np N` when N > 1.
fn worker_command(exe: &Path, ranks: u32, job: &Path) -> Command {
    if ranks <= 1 {
        let mut c = Command::new(exe);
        c.arg("lammps-worker").arg(job);
        return c;
    }
    let mut c = Command::new("mpirun");
    // Open MPI refuses root unless told; CI containers run as root.
    if running_as_root() {
        c.arg("--allow-run-as-root");
    }
    c.args(["--oversubscribe", "-np", &ranks.to_string()]).arg(exe).arg("lammps-worker").arg(job);
    c
}

fn running_as_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .map(|s| s.lines().any(|l| l.starts_with("Uid:") && l.split_whitespace().nth(1) == Some("0")))
        .unwrap_or(false)
}

fn failed(message: impl Into<String>) -> EngineError {
    EngineError::Failed { engine: "lammps".into(), message: message.into() }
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
        if self.mpi_ranks > 1 && scene.bond_materials.iter().any(|p| p.law.needs_dilatation()) {
            return Err(failed(format!(
                "--mpi {}: material.bond_law = \"{}\" fits each disc's deformation from all its bonds, which the \
                 LAMMPS bond style gathers on one rank only; run it without --mpi",
                self.mpi_ranks,
                BondLaw::VoidGrowth.name()
            )));
        }
        let workdir = self.workdir.clone().unwrap_or_else(scratch_dir);
        std::fs::create_dir_all(&workdir).map_err(|e| failed(format!("cannot create {}: {e}", workdir.display())))?;
        // The worker runs LAMMPS in this folder and LAMMPS opens the files it
        // names from there, so a relative folder would be resolved twice.
        let workdir = std::fs::canonicalize(&workdir)
            .map_err(|e| failed(format!("cannot resolve {}: {e}", workdir.display())))?;
        let job = Job { scene: scene.clone(), protocol: protocol.clone(), workdir: workdir.clone() };
        if super::worker_process::launched_by_mpirun().is_some() {
            return run_in_process(&job, observer);
        }
        let job_path = workdir.join("job.json");
        std::fs::write(&job_path, serde_json::to_vec(&job).map_err(|e| failed(e.to_string()))?)
            .map_err(|e| failed(format!("cannot write {}: {e}", job_path.display())))?;
        // The worker is this binary, unless GEPDEM_BIN names it (a test harness is not gepdem).
        let exe = match std::env::var_os("GEPDEM_BIN") {
            Some(bin) => PathBuf::from(bin),
            None => std::env::current_exe().map_err(|e| failed(format!("cannot find the gepdem binary: {e}")))?,
        };
        let session = super::worker_process::MpiSessionDir::new()
            .map_err(|e| failed(format!("cannot create an Open MPI session folder: {e}")))?;
        let mut command = worker_command(&exe, self.mpi_ranks, &job_path);
        session.apply(&mut command);
        let child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| failed(format!("cannot start the LAMMPS worker: {e}")))?;
        super::worker_process::relay("lammps", child, observer, &workdir.join("log.lammps"))
    }
}

/// Under `mpirun -np N gepdem simulate --engine lammps`, each rank runs LAMMPS
/// itself (no worker: MPI is already up), and every rank's observer sees the
/// same gathered samples. A LAMMPS error ends all ranks, as with LAMMPS itself.
fn run_in_process(job: &Job, observer: &mut dyn Observer) -> Result<RunSummary, EngineError> {
    struct Direct<'a>(&'a mut dyn Observer);
    impl worker::Sink for Direct<'_> {
        fn deliver(&mut self, message: Message) -> anyhow::Result<Control> {
            match message {
                Message::Sample(s) => Ok(self.0.sample(&s)),
                Message::Frame(f) => self.0.frame(&f).map(|_| Control::Continue),
                Message::Done(_) => Ok(Control::Continue),
            }
        }
    }
    let lmp = worker::open_job(job).map_err(|e| failed(format!("{e:#}")))?;
    worker::drive(job, &lmp, &mut Direct(observer)).map_err(|e| failed(format!("{e:#}")))
}

/// A fresh scratch directory for a run that was given no working directory.
fn scratch_dir() -> PathBuf {
    std::env::temp_dir().join(format!("gepdem-lammps-{}-{}", std::process::id(), unique()))
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::SeqCst)
}
