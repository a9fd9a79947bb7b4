//! Critical timestep of the explicit scheme, from each particle's mass over
//! the stiffness attached to it (translation and rotation separately).

use crate::laws::SoftBond;

/// Contacts can replace bonds; a particle is assumed to carry at least this many.
const MIN_COORDINATION: f64 = 6.0;

/// `self_contact[i]`: normal + shear force stiffness of a contact of particle i with its twin (N/m).
pub fn critical_timestep(
    mass: &[f64],
    inertia: &[f64],
    pairs: &[[u32; 2]],
    bonds: &[SoftBond],
    self_contact: &[f64],
) -> f64 {
    let n = mass.len();
    let mut k_trans = vec![0.0; n];
    let mut k_rot = vec![0.0; n];
    for (pair, bond) in pairs.iter().zip(bonds) {
        let k = bond.normal_stiffness() + bond.shear_stiffness();
        let lever_i = bond.lever_i * bond.rest_length_m;
        let lever_j = bond.rest_length_m - lever_i;
        for (side, lever) in [(0, lever_i), (1, lever_j)] {
            let a = pair[side] as usize;
            k_trans[a] += k;
            k_rot[a] += bond.bending_stiffness() + bond.shear_stiffness() * lever * lever;
        }
    }
    let mut dt = f64::INFINITY;
    for i in 0..n {
        let kt = k_trans[i].max(MIN_COORDINATION * self_contact[i]);
        dt = dt.min((mass[i] / kt).sqrt());
        if k_rot[i] > 0.0 {
            dt = dt.min((inertia[i] / k_rot[i]).sqrt());
        }
    }
    dt
}
