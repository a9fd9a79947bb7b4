//! What the parent and the LIGGGHTS worker exchange. Compiled into both the
//! gepdem library and the worker binary (which does not link the library), so
//! the job carries everything the worker needs already resolved from the
//! scene and protocol: per-particle masses, inertias and initial motion, the
//! bonds with their materials and dashpots, the probes as index lists.

use std::path::PathBuf;

use native_dem::laws::SoftBondParams;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Particle {
    pub position_m: [f64; 2],
    pub radius_m: f64,
    pub mass_kg: f64,
    /// The native engine's rotational inertia (disc, times the protocol's scale).
    pub inertia_kg_m2: f64,
    pub velocity_m_s: [f64; 2],
    pub spin_rad_s: f64,
    /// Moved by a `fix move`, not integrated.
    pub prescribed: bool,
    /// A prescribed particle whose spin still follows its torque (a pin).
    pub turns_freely: bool,
    /// `Scene::group_codes` of the particle, for frames.
    pub group_code: i32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bond {
    pub i: u32,
    pub j: u32,
    pub material: u16,
    /// Viscous normal dashpot (N·s/m), sized as the native engine sizes it.
    pub dashpot: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Job {
    pub workdir: PathBuf,
    /// The filled-in LIGGGHTS input, in `workdir`.
    pub input: String,
    /// ID of the `fix external` whose callback computes the bonds.
    pub bond_fix: String,
    pub particles: Vec<Particle>,
    pub bonds: Vec<Bond>,
    pub bond_materials: Vec<SoftBondParams>,
    /// A broken bond's pair touches through native_dem's linear contact, made from these.
    pub contact_stiffness_from: SoftBondParams,
    pub contact_friction: f64,
    pub timestep_s: f64,
    pub local_damping: f64,
    /// Member indices of each probe, in `Protocol::probes` order.
    pub probes: Vec<Vec<u32>>,
    pub sample_every_steps: u64,
    pub frame_every_steps: Option<u64>,
    pub max_steps: u64,
    /// The prescribed particles' speed rising during the run (`Protocol::speed_up`).
    pub speed_up: Option<crate::engine::speed_up::SpeedUp>,
}
