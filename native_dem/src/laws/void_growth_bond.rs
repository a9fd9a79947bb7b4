//! The void-growth soft bond: the paper's soft bond whose strength envelope
//! shrinks as the material around it dilates.
//!
//! Why: a ductile adhesive fails by the growth of voids, and voids grow with
//! the volume the matrix around them is made to gain (Gurson 1977; Rice &
//! Tracey 1969 in stress terms). A thin layer between stiff adherends dilates
//! when peeled (its thickness grows, its width cannot shrink) and keeps its
//! volume when sheared (simple shear is isochoric), so the same adhesive is
//! weak and brittle in peel and strong in shear: the G_IIC/G_IC ≈ 3 of
//! Table 5, and the lap joint's strength. The paper's bond knows only its own
//! stretch, so its network is tension-limited in both modes. A stress-based
//! reading (the bonds' mean stress around a bond) was measured first and
//! does not work: a bond network sheared at constant thickness to the
//! strains a ductile layer reaches (γ ≈ 3) is in tension everywhere, so its
//! mean stress weakens shear as much as peel (docs/interlaminar.md).
//!
//! The law: J̄ is the mean over the bond's two discs of J = det F, F the
//! deformation gradient fitted to each disc's intact bonds (the least-squares
//! F = A·B⁻¹ with A = Σ d·d₀ᵀ and B = Σ d₀·d₀ᵀ over its bonds' current and
//! rest vectors d, d₀, so J = det A / det B). The envelope is scaled by
//!
//!   s = exp(−α·⟨J̄ − 1⟩),   ⟨x⟩ = max(x, 0),
//!
//! in stress and in stretch alike: the bond softens on its edge stretch over
//! s, so its strength is s·σ_t and its fracture work s²·G. Damage never
//! heals: the history keeps the largest scaled stretch. α = 0 is the soft bond.

use crate::dim::Vect;

/// s = exp(−α·⟨J̄ − 1⟩), in (0, 1].
#[inline(always)]
pub fn strength_scale(sensitivity: f64, local_dilatation: f64) -> f64 {
    if local_dilatation <= 0.0 || sensitivity == 0.0 {
        return 1.0;
    }
    (-sensitivity * local_dilatation).exp()
}

/// One disc's running sums for its fitted deformation gradient:
/// A = Σ d·d₀ᵀ (row-major) and the symmetric B = Σ d₀·d₀ᵀ.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StrainFit {
    pub a_xx: f64,
    pub a_xy: f64,
    pub a_yx: f64,
    pub a_yy: f64,
    pub b_xx: f64,
    pub b_xy: f64,
    pub b_yy: f64,
}

impl StrainFit {
    /// Adds one bond seen from this disc: current vector `d` and rest vector
    /// `d0` to the other disc (the sign cancels in both sums).
    #[inline(always)]
    pub fn add(&mut self, d: Vect, d0: Vect) {
        self.a_xx += d.x * d0.x;
        self.a_xy += d.x * d0.y;
        self.a_yx += d.y * d0.x;
        self.a_yy += d.y * d0.y;
        self.b_xx += d0.x * d0.x;
        self.b_xy += d0.x * d0.y;
        self.b_yy += d0.y * d0.y;
    }

    /// J − 1 of the fitted F; 0 when the bonds do not span the plane (fewer
    /// than two, or all parallel), where no area change can be read.
    pub fn dilatation(&self) -> f64 {
        let det_b = self.b_xx * self.b_yy - self.b_xy * self.b_xy;
        let trace_b = self.b_xx + self.b_yy;
        if !(det_b > 1e-6 * trace_b * trace_b) {
            return 0.0;
        }
        let det_a = self.a_xx * self.a_yy - self.a_xy * self.a_yx;
        det_a / det_b - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn neighbours() -> Vec<Vect> {
        (0..6).map(|k| Vect::new((k as f64).cos(), (k as f64 * 1.3).sin()) * 2e-4).collect()
    }

    fn fit(f: [[f64; 2]; 2]) -> StrainFit {
        let mut s = StrainFit::default();
        for d0 in neighbours() {
            let d = Vect::new(f[0][0] * d0.x + f[0][1] * d0.y, f[1][0] * d0.x + f[1][1] * d0.y);
            s.add(d, d0);
        }
        s
    }

    #[test]
    fn an_affine_deformation_is_read_back_exactly() {
        // Uniaxial stretch with lateral contraction: J = 1.5 × 0.9.
        assert!((fit([[1.5, 0.0], [0.0, 0.9]]).dilatation() - (1.5 * 0.9 - 1.0)).abs() < 1e-12);
        // Simple shear of any size keeps the area; so does a rotation.
        assert!(fit([[1.0, 3.0], [0.0, 1.0]]).dilatation().abs() < 1e-12);
        let (c, s) = (0.7f64.cos(), 0.7f64.sin());
        assert!(fit([[c, -s], [s, c]]).dilatation().abs() < 1e-12);
    }

    #[test]
    fn too_few_bonds_read_no_dilatation() {
        let mut s = StrainFit::default();
        s.add(Vect::new(3e-4, 0.0), Vect::new(2e-4, 0.0));
        s.add(Vect::new(-3e-4, 0.0), Vect::new(-2e-4, 0.0));
        assert_eq!(s.dilatation(), 0.0);
    }

    #[test]
    fn the_scale_is_one_without_dilatation_and_falls_exponentially_with_it() {
        assert_eq!(strength_scale(2.0, -0.3), 1.0);
        assert_eq!(strength_scale(0.0, 0.3), 1.0);
        assert!((strength_scale(2.0, 0.5) - (-1.0f64).exp()).abs() < 1e-15);
    }
}
