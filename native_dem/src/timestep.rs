//! Stability of the explicit scheme.
//!
//! Velocity Verlet is stable while ω·Δt < 2 for every mode ω of the linear
//! system, so the critical timestep is 2/√λ_max, λ_max the largest eigenvalue
//! of the mass-normalised stiffness M^{-½}·K·M^{-½} over every translation
//! and rotation. It is bounded from above by block Gershgorin, one 3 × 3 block
//! (x, y, θ) per particle: λ_max ≤ max_i Σ_b (λ_max(D_b,i) + ‖B_b‖₂), D_b,i
//! the block bond b adds to its own particle and B_b the block coupling the
//! pair. Both are invariant under rotating the bond, so the bound holds in
//! any orientation the bonds turn to, and Weyl's inequality lets each bond's
//! diagonal block be bounded alone.
//!
//! A bond's shear spring acts at the bond point, so its rotational stiffness
//! k_s·ℓ² grows with the square of the bond's length, and a soft bond may
//! stretch to many times its rest length before it breaks. Rotation is not
//! allowed to set the timestep: each particle's rotational inertia is scaled
//! up, where needed, so that its rotational stiffness, at the longest length
//! its bonds reach while intact, over its inertia is no more than the
//! translational stiffness over the mass of the lightest particle. This is the
//! per-degree-of-freedom inertia scaling of quasi-static DEM (as in PFC's
//! static mode). It changes how fast rotations relax, never the equilibrium.
//! The bound is then taken with the scaled inertias, rotation and its
//! coupling to translation included.

use crate::laws::SoftBond;

/// Contacts can replace bonds; a particle is assumed to carry at least this many.
const MIN_COORDINATION: f64 = 6.0;

/// Rotational stiffness is counted twice to cover its coupling to translation.
const ROTATION_COUPLING: f64 = 2.0;

#[derive(Clone, Debug, PartialEq)]
pub struct Stability {
    /// 2/√λ, λ the block-Gershgorin bound on the largest eigenvalue (s).
    pub critical_timestep_s: f64,
    /// Per particle, the factor (≥ 1) its rotational inertia is multiplied by.
    pub inertia_scale: Vec<f64>,
}

/// One pair's springs as the bound sees them: axial, shear and bending
/// stiffness, and the two levers from the centres to the point the shear
/// spring acts at.
#[derive(Clone, Copy, Debug)]
struct PairSprings {
    normal: f64,
    shear: f64,
    /// Tension over length, F/L (N/m): a stretched bond's force turns with
    /// it, so it resists a sideways move of one disc against the other. A
    /// ductile soft bond may carry σ_t·A at a length near 2·d₀, which makes
    /// this as large as its axial stiffness.
    geometric: f64,
    bending: f64,
    lever_i: f64,
    lever_j: f64,
    /// ℓ_i + ℓ_j as the bond's longest intact length, unrounded.
    longest: f64,
}

/// Mass and rotational inertia of one side of a pair.
#[derive(Clone, Copy, Debug)]
struct Side {
    mass: f64,
    inertia: f64,
}

impl PairSprings {
    /// The bond at the longest length it reaches while intact: every
    /// rotational term of the bound grows with the levers.
    fn of_bond(bond: &SoftBond) -> PairSprings {
        let longest = bond.rest_length_m + bond.break_stretch.max(bond.onset_stretch);
        let lever_i = bond.lever_i * longest;
        PairSprings {
            normal: bond.normal_stiffness(),
            shear: bond.shear_stiffness(),
            geometric: bond.largest_tension_over_length(),
            bending: bond.bending_stiffness(),
            lever_i,
            lever_j: longest - lever_i,
            longest,
        }
    }

    /// Stiffness each side's translation sees in the limit of infinite
    /// inertia, summed over its own block and the coupling one.
    #[cfg(test)]
    fn translational_row(&self, i: Side, j: Side) -> f64 {
        self.normal.max(self.shear + self.geometric) * (1.0 / i.mass + 1.0 / (i.mass * j.mass).sqrt())
    }

    /// This pair's share of side i's Gershgorin row, λ_max(D_i) + ‖B‖₂.
    ///
    /// In the pair's own frame (normal, tangent, θ) the normal row stands
    /// apart, and the tangent and rotation rows form 2 × 2 blocks:
    /// D_i = [k_s/m_i, k_s·ℓ_i/√(m_i·I_i); ·, (k_s·ℓ_i² + k_b)/I_i] and
    /// B = [−k_s/√(m_i·m_j), k_s·ℓ_j/√(m_i·I_j); −k_s·ℓ_i/√(I_i·m_j), (k_s·ℓ_i·ℓ_j − k_b)/√(I_i·I_j)].
    fn row_i(&self, i: Side, j: Side) -> f64 {
        let (ks, li, lj) = (self.shear, self.lever_i, self.lever_j);
        // The tension's sideways stiffness acts between the centres, not at the bond point.
        let sideways = ks + self.geometric;
        let own = symmetric_2x2_largest(
            sideways / i.mass,
            ks * li / (i.mass * i.inertia).sqrt(),
            (ks * li * li + self.bending) / i.inertia,
        );
        let coupling = norm_2x2(
            -sideways / (i.mass * j.mass).sqrt(),
            ks * lj / (i.mass * j.inertia).sqrt(),
            -ks * li / (i.inertia * j.mass).sqrt(),
            (ks * li * lj - self.bending) / (i.inertia * j.inertia).sqrt(),
        );
        (self.normal / i.mass).max(own) + (self.normal / (i.mass * j.mass).sqrt()).max(coupling)
    }

    /// The same pair seen from side j.
    fn swapped(&self) -> PairSprings {
        PairSprings { lever_i: self.lever_j, lever_j: self.lever_i, ..*self }
    }
}

/// Largest eigenvalue of [[a, b], [b, d]].
fn symmetric_2x2_largest(a: f64, b: f64, d: f64) -> f64 {
    0.5 * (a + d) + (0.25 * (a - d) * (a - d) + b * b).sqrt()
}

/// Spectral norm of [[a, b], [c, d]]: the square root of Mᵀ·M's largest eigenvalue.
fn norm_2x2(a: f64, b: f64, c: f64, d: f64) -> f64 {
    symmetric_2x2_largest(a * a + c * c, a * b + c * d, b * b + d * d).sqrt()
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
    let springs: Vec<PairSprings> = bonds.iter().map(PairSprings::of_bond).collect();
    let inertia_scale = inertia_scale(mass, inertia, radius, pairs, &springs, self_contact);
    let twin = |i: usize| PairSprings {
        normal: self_contact[i].0 - self_contact[i].1,
        shear: self_contact[i].1,
        bending: 0.0,
        geometric: 0.0,
        lever_i: radius[i],
        lever_j: radius[i],
        longest: 2.0 * radius[i],
    };
    let scaled = |i: usize| Side { mass: mass[i], inertia: inertia[i] * inertia_scale[i] };
    let mut row = vec![0.0; mass.len()];
    for (&[i, j], s) in pairs.iter().zip(&springs) {
        let (i, j) = (i as usize, j as usize);
        row[i] += s.row_i(scaled(i), scaled(j));
        row[j] += s.swapped().row_i(scaled(j), scaled(i));
    }
    let largest =
        (0..mass.len()).map(|i| row[i].max(MIN_COORDINATION * twin(i).row_i(scaled(i), scaled(i)))).fold(0.0, f64::max);
    Stability { critical_timestep_s: 2.0 / largest.sqrt(), inertia_scale }
}

/// Each particle's rotational inertia factor: its rotational stiffness
/// (bending plus the shear spring on the longest lever, counted
/// [`ROTATION_COUPLING`] times) times the square of the lightest particle's
/// √(m/Σ(k_n + k_s)), over its inertia, and at least 1.
///
/// The joints' results depend on these factors, not only their stability: a
/// bonded arm bends by turning its discs, so the quick DCB's peak load moved
/// by up to 11 %, and its G by 27 %, when they were chosen otherwise. They are kept as they were
/// before the timestep became a bound, so that the bound changes the step and
/// nothing else.
fn inertia_scale(
    mass: &[f64],
    inertia: &[f64],
    radius: &[f64],
    pairs: &[[u32; 2]],
    springs: &[PairSprings],
    self_contact: &[(f64, f64)],
) -> Vec<f64> {
    let n = mass.len();
    let mut k_trans = vec![0.0; n];
    let mut k_rot = vec![0.0; n];
    for (pair, s) in pairs.iter().zip(springs) {
        for (side, lever) in [(0, s.lever_i), (1, s.lever_j)] {
            let a = pair[side] as usize;
            k_trans[a] += s.normal + s.shear;
            k_rot[a] += s.bending + s.shear * lever * s.longest;
        }
    }
    let mut reference = f64::INFINITY;
    for i in 0..n {
        k_trans[i] = k_trans[i].max(MIN_COORDINATION * self_contact[i].0);
        k_rot[i] = ROTATION_COUPLING * k_rot[i].max(MIN_COORDINATION * self_contact[i].1 * radius[i] * radius[i]);
        reference = reference.min((mass[i] / k_trans[i]).sqrt());
    }
    (0..n).map(|i| (k_rot[i] * reference * reference / inertia[i]).max(1.0)).collect()
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::dim::{self, Vect};
    use crate::laws::SoftBondParams;

    fn table4(kratio: f64) -> SoftBondParams {
        SoftBondParams { kratio, ..SoftBondParams::table4() }
    }

    /// A jittered triangular block of discs of mixed radii, bonded to their
    /// lattice neighbours: (positions, radii, pairs).
    fn block(seed: u64) -> (Vec<Vect>, Vec<f64>, Vec<[u32; 2]>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (nx, ny, pitch) = (7usize, 6usize, 2.4e-4);
        let mut position = Vec::new();
        let mut radius = Vec::new();
        for y in 0..ny {
            for x in 0..nx {
                let shift = if y % 2 == 1 { 0.5 } else { 0.0 };
                let jitter = Vect::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)) * pitch;
                position.push(Vect::new((x as f64 + shift) * pitch, y as f64 * pitch * 0.866) + jitter);
                radius.push(rng.random_range(0.8e-4..1.33e-4));
            }
        }
        let mut pairs = Vec::new();
        for i in 0..position.len() {
            for j in i + 1..position.len() {
                if (position[j] - position[i]).norm() < 1.3 * pitch {
                    pairs.push([i as u32, j as u32]);
                }
            }
        }
        (position, radius, pairs)
    }

    /// The block's discs with their Table 4 bonds (normal-to-shear ratio
    /// `kratio`), masses and inertias.
    struct Block {
        position: Vec<Vect>,
        radius: Vec<f64>,
        pairs: Vec<[u32; 2]>,
        bonds: Vec<SoftBond>,
        mass: Vec<f64>,
        inertia: Vec<f64>,
    }

    impl Block {
        fn bonded(seed: u64, kratio: f64) -> Block {
            let (position, radius, pairs) = block(seed);
            let params = table4(kratio);
            let bonds = pairs
                .iter()
                .map(|&[i, j]| {
                    let (i, j) = (i as usize, j as usize);
                    SoftBond::new(&params, radius[i], radius[j], (position[j] - position[i]).norm())
                })
                .collect();
            let mass: Vec<f64> = radius.iter().map(|&r| dim::particle_mass(1400.0, r)).collect();
            let inertia = mass.iter().zip(&radius).map(|(&m, &r)| dim::particle_inertia(m, r)).collect();
            Block { position, radius, pairs, bonds, mass, inertia }
        }
    }

    /// The largest eigenvalue of M^{-½}·K·M^{-½}, assembled in full for the
    /// block's bonds at their longest intact length, with the scaled inertias.
    fn exact_largest(position: &[Vect], mass: &[f64], inertia: &[f64], pairs: &[[u32; 2]], bonds: &[SoftBond]) -> f64 {
        let n = mass.len();
        let mut k = DMatrix::<f64>::zeros(3 * n, 3 * n);
        for (&[i, j], bond) in pairs.iter().zip(bonds) {
            let (i, j) = (i as usize, j as usize);
            let normal = (position[j] - position[i]).normalize();
            let tangent = dim::perp(normal);
            let s = PairSprings::of_bond(bond);
            // Displacement → (normal stretch, shear slip, relative rotation), as the solver measures them.
            // The last row: the sideways move of j against i, which the
            // bond's largest tension resists (its geometric stiffness).
            let mut rows = [[0.0; 6]; 4];
            rows[0] = [-normal.x, -normal.y, 0.0, normal.x, normal.y, 0.0];
            rows[1] = [-tangent.x, -tangent.y, -s.lever_i, tangent.x, tangent.y, -s.lever_j];
            rows[2] = [0.0, 0.0, -1.0, 0.0, 0.0, 1.0];
            rows[3] = [-tangent.x, -tangent.y, 0.0, tangent.x, tangent.y, 0.0];
            let dofs = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2];
            for (row, stiffness) in rows.iter().zip([s.normal, s.shear, s.bending, s.geometric]) {
                for (a, &da) in dofs.iter().enumerate() {
                    for (b, &db) in dofs.iter().enumerate() {
                        k[(da, db)] += stiffness * row[a] * row[b];
                    }
                }
            }
        }
        let weight: Vec<f64> = (0..3 * n).map(|d| if d % 3 == 2 { inertia[d / 3] } else { mass[d / 3] }).collect();
        for a in 0..3 * n {
            for b in 0..3 * n {
                k[(a, b)] /= (weight[a] * weight[b]).sqrt();
            }
        }
        k.symmetric_eigen().eigenvalues.max()
    }

    #[test]
    fn the_bound_holds_and_stays_close_to_the_largest_eigenvalue() {
        for (seed, kratio) in [(1, 3.6), (2, 1.0), (3, 0.5), (4, 8.0)] {
            let Block { position, radius, pairs, bonds, mass, inertia } = Block::bonded(seed, kratio);
            let none = vec![(0.0, 0.0); mass.len()];
            let st = stability(&mass, &inertia, &radius, &pairs, &bonds, &none);
            let scaled: Vec<f64> = inertia.iter().zip(&st.inertia_scale).map(|(i, s)| i * s).collect();
            let exact = exact_largest(&position, &mass, &scaled, &pairs, &bonds);
            let bound = 4.0 / (st.critical_timestep_s * st.critical_timestep_s);
            assert!(exact <= bound * (1.0 + 1e-12), "seed {seed}, K = {kratio}: λ {exact:e} above the bound {bound:e}");
            // On a block this small Gershgorin sits about twice above λ.
            assert!(bound <= 3.0 * exact, "seed {seed}, K = {kratio}: the bound {bound:e} is loose (λ {exact:e})");
            // The inertia scaling keeps rotation from setting the timestep:
            // the bound is within the coupling terms of the translational one.
            let translational = (0..mass.len())
                .map(|p| {
                    pairs.iter().zip(&bonds).filter(|(pair, _)| pair.contains(&(p as u32))).fold(
                        0.0,
                        |sum, (pair, b)| {
                            let q = if pair[0] == p as u32 { pair[1] } else { pair[0] } as usize;
                            let side = |k: usize| Side { mass: mass[k], inertia: inertia[k] };
                            sum + PairSprings::of_bond(b).translational_row(side(p), side(q))
                        },
                    )
                })
                .fold(0.0, f64::max);
            assert!(bound <= 2.0 * translational, "seed {seed}: rotation sets the bound {bound:e} ({translational:e})");
            assert!(st.inertia_scale.iter().all(|&s| s >= 1.0));
        }
    }

    #[test]
    fn a_contact_floor_covers_bonds_that_become_contacts() {
        let Block { radius, pairs, bonds, mass, inertia, .. } = Block::bonded(5, 3.6);
        let params = table4(3.6);
        // Without bonds, the floor alone: six twins of equal mass, each 2·k_n/m.
        let stiff: Vec<(f64, f64)> = radius
            .iter()
            .map(|&r| {
                let twin = SoftBond::new(&params, r, r, 2.0 * r);
                (twin.normal_stiffness() + twin.shear_stiffness(), twin.shear_stiffness())
            })
            .collect();
        let floor = stability(&mass, &inertia, &radius, &[], &[], &stiff).critical_timestep_s;
        let lightest = (0..mass.len()).min_by(|&a, &b| mass[a].total_cmp(&mass[b])).unwrap();
        let translational = 2.0 * MIN_COORDINATION * (stiff[lightest].0 - stiff[lightest].1) / mass[lightest];
        let bonded = stability(&mass, &inertia, &radius, &pairs, &bonds, &stiff).critical_timestep_s;
        assert!(floor <= 2.0 / translational.sqrt(), "{floor:e}");
        assert!(floor >= 0.5 * 2.0 / translational.sqrt(), "{floor:e}");
        assert!(bonded <= floor * (1.0 + 1e-12));
    }
}
