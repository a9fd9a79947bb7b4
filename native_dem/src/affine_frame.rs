//! How far the discs have moved since the contact list was built, measured
//! against an affine map of their displacements instead of from rest. A
//! specimen stretched as a whole keeps its neighbours: its list stays valid
//! long after every disc has moved a skin, which the plain Verlet-list rule
//! (rebuild once any disc has moved half a skin) would not see.
//!
//! The rule holds for any map. With x the positions at the build, a pair
//! left out of the list was at least r_i + r_j + skin apart. Its separation
//! now is (I + A)·(x_j − x_i) plus the two residuals e = d − (A·(x − c) + s),
//! so it is at least σ_min(I + A)·(r_i + r_j + skin) − 2·e_max. While that
//! stays above r_i + r_j for the largest r_i + r_j, no pair outside the list
//! can touch. With A = 0 and s = 0 it is the plain rule, and the solver
//! rebuilds only once both say a pair may be missing: either alone suffices.

use nalgebra::Matrix2;

use crate::dim::Vect;

/// Every this many-th disc feeds the fit: a handful of discs settles an
/// affine map, and one fixed, ordered sample keeps it the same on any number
/// of threads.
const FIT_EVERY: usize = 8;

#[derive(Clone, Debug)]
pub(crate) struct AffineFrame {
    /// Displacement gradient: d ≈ A·(x_build − centre) + shift.
    gradient: Matrix2<f64>,
    centre: Vect,
    shift: Vect,
}

impl AffineFrame {
    /// No map: residuals are the displacements themselves.
    pub fn at_rest() -> AffineFrame {
        AffineFrame { gradient: Matrix2::zeros(), centre: Vect::zeros(), shift: Vect::zeros() }
    }

    pub fn is_at_rest(&self) -> bool {
        self.gradient == Matrix2::zeros() && self.shift == Vect::zeros()
    }

    /// The least-squares map of the sampled discs' displacements since `at_build`.
    pub fn fit(at_build: &[Vect], position: &[Vect]) -> AffineFrame {
        let sample = (0..at_build.len()).step_by(FIT_EVERY);
        let count = sample.len() as f64;
        if count < 3.0 {
            return AffineFrame::at_rest();
        }
        let (mut centre, mut shift) = (Vect::zeros(), Vect::zeros());
        for i in sample.clone() {
            centre += at_build[i];
            shift += position[i] - at_build[i];
        }
        centre /= count;
        shift /= count;
        let (mut moment, mut cross) = (Matrix2::zeros(), Matrix2::zeros());
        for i in sample {
            let c = at_build[i] - centre;
            moment += c * c.transpose();
            cross += (position[i] - at_build[i] - shift) * c.transpose();
        }
        match moment.try_inverse() {
            Some(inverse) if inverse.iter().all(|v| v.is_finite()) => {
                AffineFrame { gradient: cross * inverse, centre, shift }
            }
            _ => AffineFrame::at_rest(),
        }
    }

    /// The square of what this map leaves unexplained of `displacement`, a
    /// disc's move since it was at `at_build`.
    #[inline(always)]
    pub fn residual_sq(&self, displacement: Vect, at_build: Vect) -> f64 {
        (displacement - self.gradient * (at_build - self.centre) - self.shift).norm_squared()
    }

    /// Whether a pair left out of a list built with `skin` may now touch,
    /// given the largest residual and the largest r_i + r_j.
    pub fn may_admit_new_pair(&self, largest_residual_sq: f64, largest_contact: f64, skin: f64) -> bool {
        // Rounding must never tip the test the unsafe way.
        const MARGIN: f64 = 1e-9;
        let m = Matrix2::identity() + self.gradient;
        let half_frobenius = 0.5 * m.norm_squared();
        let det = m.determinant();
        let sigma_min =
            (half_frobenius - (half_frobenius * half_frobenius - det * det).max(0.0).sqrt()).max(0.0).sqrt();
        // A stretch (σ > 1) cannot be credited: the closest pairs may be the
        // smallest, whose r_i + r_j it does not scale.
        let sigma_min = sigma_min.min(1.0);
        let closest =
            sigma_min * (1.0 - MARGIN) * (largest_contact + skin) - 2.0 * largest_residual_sq.sqrt() * (1.0 + MARGIN);
        !(closest >= largest_contact)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> Vec<Vect> {
        (0..200).map(|k| Vect::new((k % 20) as f64 * 1e-4, (k / 20) as f64 * 1.1e-4)).collect()
    }

    #[test]
    fn an_affine_stretch_leaves_no_residual_and_is_measured_by_its_smallest_stretch() {
        let build = lattice();
        let a = Matrix2::new(0.05, 0.01, 0.0, -0.02);
        let moved: Vec<Vect> = build.iter().map(|x| x + a * x + Vect::new(3e-4, -1e-4)).collect();
        let frame = AffineFrame::fit(&build, &moved);
        let worst = build.iter().zip(&moved).map(|(b, x)| frame.residual_sq(x - b, *b)).fold(0.0, f64::max);
        assert!(worst.sqrt() < 1e-15, "residual {worst:e} m² of an affine move");
        // Closest approach of a pair 2e-4 + 0.6e-4 apart at the build: σ_min·2.6e-4,
        // with σ_min ≈ 0.98 (the −2 % contraction), so 2.548e-4 > 2e-4: still safe.
        assert!(!frame.may_admit_new_pair(worst, 2e-4, 0.6e-4));
        // A contraction of 30 % closes the skin.
        let squeeze: Vec<Vect> = build.iter().map(|x| x * 0.7).collect();
        let frame = AffineFrame::fit(&build, &squeeze);
        assert!(frame.may_admit_new_pair(0.0, 2e-4, 0.6e-4));
    }

    #[test]
    fn at_rest_it_is_the_half_skin_rule() {
        let frame = AffineFrame::at_rest();
        let skin: f64 = 0.6e-4;
        assert!(!frame.may_admit_new_pair((0.499 * skin).powi(2), 2e-4, skin));
        assert!(frame.may_admit_new_pair((0.501 * skin).powi(2), 2e-4, skin));
    }
}
