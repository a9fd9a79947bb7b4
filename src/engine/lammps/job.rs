//! What the LAMMPS engine hands its worker process, and which MPI rank a
//! process is: shared by the engine and the worker without either reaching
//! into the other.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::engine::interface::Protocol;
use crate::scene::Scene;

/// What the parent hands the worker.
#[derive(Serialize, Deserialize)]
pub struct Job {
    pub scene: Scene,
    pub protocol: Protocol,
    pub workdir: PathBuf,
}

/// This process's rank under `mpirun` (0 otherwise): only rank 0 writes results.
pub fn mpi_rank() -> u32 {
    std::env::var("OMPI_COMM_WORLD_RANK").ok().and_then(|r| r.parse().ok()).unwrap_or(0)
}
