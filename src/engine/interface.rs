//! What an engine is and what it is given: the [`Engine`] trait, the
//! [`Protocol`] a scene runs under, the [`Observer`] it reports to, and the
//! options it is built with. The registry that names the engines is in the
//! parent module, so an engine never reaches up into the list that holds it.

use serde::{Deserialize, Serialize};

use super::records::{Frame, RunSummary, Sample};
pub use super::speed_up::SpeedUp;
use crate::scene::Scene;

/// Prescribed rigid motion of a group: constant velocity, spin held at zero.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupMotion {
    pub group: String,
    pub velocity_m_s: [f64; 2],
}

/// Initial velocity of the free particles: v = rate ⊙ (x − origin), a homogeneous
/// stretching field, so that a test starting at full loading speed launches no stress wave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitialStretch {
    pub origin_m: [f64; 2],
    pub rate_1_s: [f64; 2],
}

impl Protocol {
    /// A protocol with the stepping and solver settings every test shares,
    /// no motions, probes or initial velocities yet, and `max_steps` 0.
    pub fn with_stepping(
        label: &str,
        solver: &crate::config::SolverConfig,
        scene: &Scene,
        stepping: &crate::timestep::Stepping,
    ) -> Protocol {
        Protocol {
            label: label.into(),
            timestep_s: stepping.timestep_s,
            mass_scale: stepping.mass_scale,
            inertia_scale: stepping.inertia_scale.clone(),
            local_damping: solver.local_damping,
            bond_damping_ratio: solver.bond_damping_ratio,
            skin_m: solver.skin_fraction * scene.min_radius_m(),
            motions: Vec::new(),
            speed_up: None,
            initial_stretch: None,
            initial_velocity_m_s: Vec::new(),
            initial_spin_rad_s: Vec::new(),
            turning_freely: Vec::new(),
            probes: Vec::new(),
            sample_every_steps: 1,
            frame_every_steps: None,
            max_steps: 0,
        }
    }

    /// The motions' speed multiple during step `step` (counted from 1).
    pub fn speed_factor(&self, step: u64) -> f64 {
        self.speed_up.map_or(1.0, |s| s.factor_at(step))
    }

    /// Initial spin of free particle `i` (rad/s).
    pub fn initial_spin(&self, i: usize) -> f64 {
        self.initial_spin_rad_s.get(i).copied().unwrap_or(0.0)
    }

    /// Initial velocity of free particle `i` at `x`.
    pub fn initial_velocity(&self, i: usize, x: [f64; 2]) -> [f64; 2] {
        match self.initial_velocity_m_s.get(i) {
            Some(v) => *v,
            None => self.initial_stretch.as_ref().map_or([0.0, 0.0], |f| f.velocity_at(x)),
        }
    }
}

impl InitialStretch {
    pub fn velocity_at(&self, x: [f64; 2]) -> [f64; 2] {
        [self.rate_1_s[0] * (x[0] - self.origin_m[0]), self.rate_1_s[1] * (x[1] - self.origin_m[1])]
    }
}

/// How to run a scene: identical numbers for every engine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// A name for the run's input files and their header comment (the virtual
    /// test's). No engine reads behaviour from it: the scene and the motions
    /// say everything about the run.
    pub label: String,
    pub timestep_s: f64,
    /// Mass multiplier (density scaling) for quasi-static runs.
    pub mass_scale: f64,
    /// Per particle, a further multiplier of the rotational inertia (see `native_dem::timestep`).
    pub inertia_scale: Vec<f64>,
    pub local_damping: f64,
    pub bond_damping_ratio: f64,
    /// Neighbour-list skin (m).
    pub skin_m: f64,
    pub motions: Vec<GroupMotion>,
    /// The motions' speed rising during the run; `None` keeps it constant.
    #[serde(default)]
    pub speed_up: Option<SpeedUp>,
    pub initial_stretch: Option<InitialStretch>,
    /// Per particle, an initial velocity that replaces the stretching field
    /// (e.g. a beam's deflection shape); empty for none.
    pub initial_velocity_m_s: Vec<[f64; 2]>,
    /// Per particle, an initial spin (rad/s), e.g. a bending beam's section
    /// rotation rate; empty for none.
    pub initial_spin_rad_s: Vec<f64>,
    /// Groups of `motions` whose rotation follows their torque (pins that pass
    /// no moment); the others keep their initial spin.
    pub turning_freely: Vec<String>,
    /// Groups whose total interaction force and mean position each sample reports.
    pub probes: Vec<String>,
    pub sample_every_steps: u64,
    pub frame_every_steps: Option<u64>,
    pub max_steps: u64,
}

/// Bond state as written to VTK: 0 intact, 1 softening, 2 broken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BondView {
    Intact = 0,
    Softening = 1,
    Broken = 2,
}

pub enum Control {
    Continue,
    Stop,
}

/// `Send` because an engine may drive the run from one of its worker threads.
pub trait Observer: Send {
    fn sample(&mut self, sample: &Sample) -> Control;
    /// Called when a frame is due; an error aborts the run.
    fn frame(&mut self, _frame: &Frame) -> anyhow::Result<()> {
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("{engine} engine: {message}")]
    Unstable { engine: String, message: String },
    #[error("{engine} engine: {message}")]
    Failed { engine: String, message: String },
    #[error("observer: {0}")]
    Observer(anyhow::Error),
}

pub trait Engine {
    fn name(&self) -> &'static str;
    fn run(
        &mut self,
        scene: &Scene,
        protocol: &Protocol,
        observer: &mut dyn Observer,
    ) -> Result<RunSummary, EngineError>;
}

pub struct EngineOptions {
    pub threads: Option<usize>,
    /// Where an external engine keeps its input files and log (a temporary directory if `None`).
    pub workdir: Option<std::path::PathBuf>,
    /// MPI ranks for an engine that can use them (LAMMPS); `None` runs serially.
    pub mpi_ranks: Option<u32>,
}
