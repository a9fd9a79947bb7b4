//! Stability of the explicit scheme.
//!
//! The timestep is set by translation: each particle's mass over the force
//! stiffness attached to it. Rotation is not allowed to set it. A bond's
//! shear spring acts at the bond point, half-way along the bond, so its
//! rotational stiffness K_s·ℓ² grows with the square of the bond's length. A
//! soft bond may stretch to many times its rest length before it breaks.
//! Instead, each particle's rotational inertia is scaled up, where needed, so
//! that its rotational limit is no tighter than the translational one. The
//! bound uses the longest length its bonds can reach while intact. This is
//! the per-degree-of-freedom inertia scaling of quasi-static DEM (as in PFC's
//! static mode). It changes how fast rotations relax, never the equilibrium.

use crate::laws::SoftBond;

/// Contacts can replace bonds; a particle is assumed to carry at least this many.
const MIN_COORDINATION: f64 = 6.0;

/// Rotational stiffness is counted twice to cover its coupling to translation (Gershgorin).
const ROTATION_COUPLING: f64 = 2.0;

#[derive(Clone, Debug, PartialEq)]
pub struct Stability {
    /// sqrt(min_i m_i / Σk_i) (s).
    pub critical_timestep_s: f64,
    /// Per particle, the factor (≥ 1) its rotational inertia is multiplied by.
    pub inertia_scale: Vec<f64>,
}

/// `self_contact[i]`: (normal + shear, shear) force stiffness of a contact of particle i with its twin (N/m).
pub fn stability(
    mass: &[f64],
    inertia: &[f64],
    radius: &[f64],
    pairs: &[[u32; 2]],
    bonds: &[SoftBond],
    self_contact: &[(f64, f64)],
) -> Stability {
    let n = mass.len();
    let mut k_trans = vec![0.0; n];
    let mut k_rot = vec![0.0; n];
    for (pair, bond) in pairs.iter().zip(bonds) {
        let k = bond.normal_stiffness() + bond.shear_stiffness();
        // No intact bond is longer than this: its edge stretch would have broken it.
        let longest = bond.rest_length_m + bond.break_stretch.max(bond.onset_stretch);
        let lever_i = bond.lever_i * longest;
        for (side, lever) in [(0, lever_i), (1, longest - lever_i)] {
            let a = pair[side] as usize;
            k_trans[a] += k;
            k_rot[a] += bond.bending_stiffness() + bond.shear_stiffness() * lever * longest;
        }
    }
    let mut dt = f64::INFINITY;
    for i in 0..n {
        k_trans[i] = k_trans[i].max(MIN_COORDINATION * self_contact[i].0);
        k_rot[i] = ROTATION_COUPLING * k_rot[i].max(MIN_COORDINATION * self_contact[i].1 * radius[i] * radius[i]);
        dt = dt.min((mass[i] / k_trans[i]).sqrt());
    }
    let inertia_scale = (0..n).map(|i| (k_rot[i] * dt * dt / inertia[i]).max(1.0)).collect();
    Stability { critical_timestep_s: dt, inertia_scale }
}
