//! Analytic theories of joint specimens that the virtual tests are checked
//! against and calibrated by: a DCB arm on an elastic foundation, the
//! Goland–Reissner lap joint, the ENF as two beams on an elastic interface.

use crate::reduction::cbbm::enf_shear_compliance;

/// Beam on a Winkler foundation (Kanninen 1973): each arm of a DCB, of
/// flexural rigidity EI = E·h³/12 per unit width, rests on the adhesive as on
/// springs of stiffness `k` per unit area (Pa/m). In a symmetric DCB the layer
/// opens by twice the arm's deflection, so an arm sees k = 2·k_layer, k_layer
/// the layer's traction per opening between rigid adherends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DcbOnFoundation {
    pub a_m: f64,
    pub h_m: f64,
    pub e_pa: f64,
    pub g_pa: f64,
    pub foundation_pa_per_m: f64,
}

impl DcbOnFoundation {
    fn flexural_rigidity(&self) -> f64 {
        self.e_pa * self.h_m.powi(3) / 12.0
    }

    /// λ = (k/(4EI))^¼ (1/m): 1/λ is how far beyond the crack tip the arm still bends.
    pub fn lambda_1_m(&self) -> f64 {
        (self.foundation_pa_per_m / (4.0 * self.flexural_rigidity())).powf(0.25)
    }

    /// Load-line opening per unit load (m per N/m), each arm a Timoshenko
    /// cantilever of free length a on the foundation:
    /// δ/P = 2[(a³ + 3a²/λ + 3a/λ² + 3/(2λ³))/(3EI) + a/(κGh)], κ = 5/6.
    pub fn compliance_m_per_n_per_m(&self) -> f64 {
        let (a, l) = (self.a_m, self.lambda_1_m());
        let bending =
            (a.powi(3) + 3.0 * a * a / l + 3.0 * a / l.powi(2) + 1.5 / l.powi(3)) / (3.0 * self.flexural_rigidity());
        2.0 * (bending + a / (5.0 / 6.0 * self.g_pa * self.h_m))
    }

    /// Opening of the layer at the crack tip per unit load-line load (m per N/m):
    /// twice the arm's deflection there, P(1 + λa)/(2EIλ³) each.
    pub fn crack_tip_opening_m_per_n_per_m(&self) -> f64 {
        let l = self.lambda_1_m();
        (1.0 + l * self.a_m) / (self.flexural_rigidity() * l.powi(3))
    }

    /// One arm's static deflection and slope at `x_m` from the load line, per
    /// unit load-line load (m and rad per N/m), bending only: a cantilever over
    /// the free length a, then the foundation's decaying wave (Hetényi's
    /// semi-infinite beam under the end force P and moment Pa).
    pub fn arm_deflection(&self, x_m: f64) -> (f64, f64) {
        let (a, l, ei) = (self.a_m, self.lambda_1_m(), self.flexural_rigidity());
        if x_m < a {
            let s = a - x_m;
            let (w0, theta0) = ((1.0 + l * a) / (2.0 * ei * l.powi(3)), (1.0 + 2.0 * l * a) / (2.0 * ei * l * l));
            (w0 + theta0 * s + s * s * (3.0 * a - s) / (6.0 * ei), -(theta0 + s * (2.0 * a - s) / (2.0 * ei)))
        } else {
            let (c, sn, decay) = ((l * (x_m - a)).cos(), (l * (x_m - a)).sin(), (-l * (x_m - a)).exp());
            (
                decay * ((1.0 + l * a) * c - l * a * sn) / (2.0 * ei * l.powi(3)),
                -decay * ((1.0 + 2.0 * l * a) * c + sn) / (2.0 * ei * l * l),
            )
        }
    }

    /// The crack length at which this specimen has compliance `c` (m per N/m),
    /// by bisection (the compliance grows with a); `None` outside (0, 10·a].
    pub fn crack_length_at_compliance(&self, c: f64) -> Option<f64> {
        let at = |a: f64| DcbOnFoundation { a_m: a, ..*self }.compliance_m_per_n_per_m();
        let (mut lo, mut hi) = (0.0, 10.0 * self.a_m);
        if !(c > at(lo) && c < at(hi)) {
            return None;
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if at(mid) < c {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// G (J/m²) at load `p` (N/m) for crack length `a_m` on this foundation.
    pub fn energy_release_rate(&self, p: f64, a_m: f64) -> f64 {
        let arm = DcbOnFoundation { a_m, ..*self };
        (p / arm.load_at_energy_release_rate(1.0)).powi(2)
    }

    /// Load per unit width (N/m) at which G = P²/2·dC/da reaches `g_j_m2`:
    /// G = P²[(a + 1/λ)²/EI + 1/(κGh)].
    pub fn load_at_energy_release_rate(&self, g_j_m2: f64) -> f64 {
        let arm = (self.a_m + 1.0 / self.lambda_1_m()).powi(2) / self.flexural_rigidity()
            + 1.0 / (5.0 / 6.0 * self.g_pa * self.h_m);
        (g_j_m2 / arm).sqrt()
    }
}

/// Goland–Reissner's peak-to-average adhesive shear stress in a balanced
/// single-lap joint (Goland & Reissner, J. Appl. Mech. 11, 1944, the case of
/// a flexible adhesive layer), overlap 2c, adherends of thickness t and
/// in-plane modulus E, adhesive layer of shear stiffness k_s = G_a/t_a per
/// unit area, load P per unit width:
///   τ_max/τ_avg = ¼[λc(1+3k)·coth(λc) + 3(1−k)],  λ² = 8k_s/(E·t),
/// with the bending-moment factor k = 1/(1 + 2√2·tanh(u·c)),
/// u = √(3(1−ν²)/2)·√(P/(E·t))/t. The factor 8 (against Volkersen's 2) is
/// each adherend's bending under the shear it carries on one face.
pub fn goland_reissner_shear_concentration(
    half_overlap_m: f64,
    adherend_thickness_m: f64,
    adherend_modulus_pa: f64,
    poisson_ratio: f64,
    adhesive_shear_stiffness_pa_per_m: f64,
    load_n_per_m: f64,
) -> f64 {
    let (c, t, e) = (half_overlap_m, adherend_thickness_m, adherend_modulus_pa);
    let lambda_c = (8.0 * adhesive_shear_stiffness_pa_per_m / (e * t)).sqrt() * c;
    let u = (1.5 * (1.0 - poisson_ratio * poisson_ratio)).sqrt() * (load_n_per_m.max(0.0) / (e * t)).sqrt() / t;
    let k = 1.0 / (1.0 + 2.0 * 2f64.sqrt() * (u * c).tanh());
    let coth = if lambda_c < 1e-6 { 1.0 / lambda_c.max(f64::MIN_POSITIVE) } else { 1.0 / lambda_c.tanh() };
    0.25 * (lambda_c * (1.0 + 3.0 * k) * coth + 3.0 * (1.0 - k))
}

/// ENF load-point compliance per unit width (m per N/m) of a perfectly bonded
/// specimen with arms of thickness h, span 2L and crack a whose faces stay in
/// contact, by Timoshenko beam theory (Carlsson, Gillespie & Pipes, J. Compos.
/// Mater. 20, 1986; the form used by ASTM D7905 and by de Moura et al., 2009):
/// C = (3a³ + 2L³)/(8Eh³) + 3L/(10Gh).
pub fn enf_compliance_perfect_bond(a_m: f64, half_span_m: f64, h_m: f64, e_pa: f64, g_pa: f64) -> f64 {
    (3.0 * a_m.powi(3) + 2.0 * half_span_m.powi(3)) / (8.0 * e_pa * h_m.powi(3))
        + enf_shear_compliance(half_span_m, h_m, g_pa)
}

/// One arm of a two-beam joint model: elastic thickness, moduli, and the
/// distance from its centroid to the adhesive face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    pub thickness_m: f64,
    pub youngs_modulus_pa: f64,
    pub shear_modulus_pa: f64,
    pub face_offset_m: f64,
}

/// An ENF specimen as two Timoshenko beams joined over the bond line by an
/// elastic interface (Newmark, Siess & Viest's partial-interaction beam; for
/// ENF, Wang & Qiao, Compos. Sci. Technol. 64, 2004), per unit width. x runs
/// along the arms from one free end; the bottom arm rests on two supports and
/// the load acts on the top arm. The adhesive resists the slip of its faces
/// relative to a rigid rotation, s = u_top − u_bottom + t·w̄′, with shear
/// stiffness k_s per unit area, and their opening w_top − w_bottom with k_n.
/// Outside the bond line (the pre-crack) the arms do not interact: a crack
/// whose faces have not touched.
#[derive(Clone, Debug, PartialEq)]
pub struct EnfInterfaceModel {
    pub length_m: f64,
    pub supports_m: [f64; 2],
    pub load_m: f64,
    pub bond_from_m: f64,
    pub bond_to_m: f64,
    pub bottom: Arm,
    pub top: Arm,
    pub adhesive_thickness_m: f64,
    pub shear_stiffness_pa_per_m: f64,
    pub normal_stiffness_pa_per_m: f64,
    /// Elastic restraints where the supports and the load act (a real roller
    /// has none; a test rig's may have some).
    pub point_springs: Vec<PointSpring>,
}

/// A spring at x on one arm: along x at a point `y_offset_m` above the arm's
/// centroid (its axial displacement there is u − y·θ), and on the rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointSpring {
    pub x_m: f64,
    pub top: bool,
    pub y_offset_m: f64,
    pub axial_n_per_m: f64,
    pub rotational_n_m_per_rad: f64,
}

/// Displacements under a unit downward load (per N/m of load).
#[derive(Clone, Debug)]
pub struct EnfInterfaceSolution {
    pub x_m: Vec<f64>,
    /// Per node, of the bottom and the top arm: axial displacement u of the
    /// centroid, deflection w (up positive) and section rotation θ
    /// (anticlockwise positive, so that u(y) = u − (y − y_c)·θ).
    pub bottom: Vec<[f64; 3]>,
    pub top: Vec<[f64; 3]>,
    /// Load-point deflection per unit load (m per N/m).
    pub compliance_m_per_n_per_m: f64,
    /// Largest approach of the arms over the pre-crack per unit load (m per
    /// N/m): the faces touch once it times the load reaches the bond-line gap.
    pub crack_closure_m_per_n_per_m: f64,
}

impl EnfInterfaceSolution {
    /// (u, w, θ) of the bottom (`top` false) or top arm at x, linearly interpolated.
    pub fn at(&self, x: f64, top: bool) -> [f64; 3] {
        let field = if top { &self.top } else { &self.bottom };
        let k = self.x_m.partition_point(|&xk| xk <= x).clamp(1, self.x_m.len() - 1);
        let (x0, x1) = (self.x_m[k - 1], self.x_m[k]);
        let t = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
        [0, 1, 2].map(|j| field[k - 1][j] + t * (field[k][j] - field[k - 1][j]))
    }
}

/// Solves [`EnfInterfaceModel`] by finite elements fine enough to be its exact
/// solution (elements of a twentieth of the thinner arm; two-node Timoshenko
/// elements with one-point shear integration, the interface integrated at two
/// Gauss points). `None` for a model that does not hold together.
pub fn enf_compliance_on_interface(m: &EnfInterfaceModel) -> Option<EnfInterfaceSolution> {
    let h_element = m.bottom.thickness_m.min(m.top.thickness_m) / 20.0;
    let mut breaks = vec![0.0, m.length_m, m.supports_m[0], m.supports_m[1], m.load_m, m.bond_from_m, m.bond_to_m];
    breaks.retain(|x| x.is_finite());
    breaks.iter_mut().for_each(|x| *x = x.clamp(0.0, m.length_m));
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let mut x = vec![0.0];
    for w in breaks.windows(2) {
        let n = ((w[1] - w[0]) / h_element).ceil().max(1.0) as usize;
        x.extend((1..=n).map(|k| w[0] + (w[1] - w[0]) * k as f64 / n as f64));
    }
    let nodes = x.len();
    let node_at = |xq: f64| (0..nodes).min_by(|&a, &b| (x[a] - xq).abs().total_cmp(&(x[b] - xq).abs())).unwrap();
    const PER_NODE: usize = 6;
    let mut k = Banded::new(PER_NODE * nodes, 2 * PER_NODE - 1);
    for e in 0..nodes - 1 {
        let le = x[e + 1] - x[e];
        let base = PER_NODE * e;
        for (arm, off) in [(&m.bottom, 0), (&m.top, 3)] {
            let (ea, ei) =
                (arm.youngs_modulus_pa * arm.thickness_m, arm.youngs_modulus_pa * arm.thickness_m.powi(3) / 12.0);
            let kga = 5.0 / 6.0 * arm.shear_modulus_pa * arm.thickness_m;
            let (u, w, th) = (base + off, base + off + 1, base + off + 2);
            k.add_outer(&[(u, -1.0), (u + PER_NODE, 1.0)], ea / le);
            k.add_outer(&[(th, -1.0), (th + PER_NODE, 1.0)], ei / le);
            let shear = [(w, -1.0 / le), (th, -0.5), (w + PER_NODE, 1.0 / le), (th + PER_NODE, -0.5)];
            k.add_outer(&shear, kga * le);
        }
        let mid = 0.5 * (x[e] + x[e + 1]);
        if mid > m.bond_from_m && mid < m.bond_to_m {
            let (e1, e2, t) = (m.bottom.face_offset_m, m.top.face_offset_m, m.adhesive_thickness_m);
            for xi in [-1.0 / 3f64.sqrt(), 1.0 / 3f64.sqrt()] {
                let (na, nb) = (0.5 * (1.0 - xi), 0.5 * (1.0 + xi));
                let (a, b) = (base, base + PER_NODE);
                let dw = 0.5 * t / le;
                let slip = [
                    (a, -na),
                    (b, -nb),
                    (a + 2, e1 * na),
                    (b + 2, e1 * nb),
                    (a + 3, na),
                    (b + 3, nb),
                    (a + 5, e2 * na),
                    (b + 5, e2 * nb),
                    (a + 1, -dw),
                    (b + 1, dw),
                    (a + 4, -dw),
                    (b + 4, dw),
                ];
                k.add_outer(&slip, m.shear_stiffness_pa_per_m * 0.5 * le);
                let opening = [(a + 4, na), (b + 4, nb), (a + 1, -na), (b + 1, -nb)];
                k.add_outer(&opening, m.normal_stiffness_pa_per_m * 0.5 * le);
            }
        }
    }
    for spring in &m.point_springs {
        let u = PER_NODE * node_at(spring.x_m) + if spring.top { 3 } else { 0 };
        k.add_outer(&[(u, 1.0), (u + 2, -spring.y_offset_m)], spring.axial_n_per_m);
        k.add_outer(&[(u + 2, 1.0)], spring.rotational_n_m_per_rad);
    }
    let mut f = vec![0.0; PER_NODE * nodes];
    let load_node = node_at(m.load_m);
    f[PER_NODE * load_node + 4] = -1.0;
    let (left, right) = (node_at(m.supports_m[0]), node_at(m.supports_m[1]));
    let mut held = vec![PER_NODE * left + 1, PER_NODE * right + 1, PER_NODE * left];
    if !(m.shear_stiffness_pa_per_m > 0.0) {
        // Nothing ties the top arm along x: hold it where it is loaded.
        held.push(PER_NODE * load_node + 3);
    }
    for dof in held {
        k.fix(dof);
        f[dof] = 0.0;
    }
    let d = k.solve(f)?;
    let field = |off: usize| (0..nodes).map(|n| [0, 1, 2].map(|j| d[PER_NODE * n + off + j])).collect::<Vec<_>>();
    let (bottom, top) = (field(0), field(3));
    let closure = (0..nodes)
        .filter(|&n| x[n] < m.bond_from_m || x[n] > m.bond_to_m)
        .map(|n| bottom[n][1] - top[n][1])
        .fold(0.0, f64::max);
    Some(EnfInterfaceSolution {
        compliance_m_per_n_per_m: -top[load_node][1],
        crack_closure_m_per_n_per_m: closure,
        x_m: x,
        bottom,
        top,
    })
}

/// A symmetric banded matrix (lower band stored) with a Cholesky solve.
struct Banded {
    n: usize,
    bw: usize,
    a: Vec<f64>,
}

impl Banded {
    fn new(n: usize, bw: usize) -> Banded {
        Banded { n, bw, a: vec![0.0; n * (bw + 1)] }
    }

    fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        &mut self.a[i * (self.bw + 1) + (i - j)]
    }

    /// Adds scale · b bᵀ for a sparse vector b of (index, value).
    fn add_outer(&mut self, b: &[(usize, f64)], scale: f64) {
        for &(i, bi) in b {
            for &(j, bj) in b {
                if j <= i {
                    *self.at(i, j) += scale * bi * bj;
                }
            }
        }
    }

    /// Holds a degree of freedom at zero.
    fn fix(&mut self, dof: usize) {
        for j in dof.saturating_sub(self.bw)..=(dof + self.bw).min(self.n - 1) {
            *self.at(dof, j) = 0.0;
        }
        *self.at(dof, dof) = 1.0;
    }

    fn solve(mut self, mut b: Vec<f64>) -> Option<Vec<f64>> {
        let (n, bw) = (self.n, self.bw);
        for i in 0..n {
            for j in i.saturating_sub(bw)..=i {
                let mut sum = *self.at(i, j);
                for k in i.saturating_sub(bw)..j {
                    sum -= self.a[i * (bw + 1) + (i - k)] * self.a[j * (bw + 1) + (j - k)];
                }
                if i == j {
                    if !(sum > 0.0) {
                        return None;
                    }
                    *self.at(i, i) = sum.sqrt();
                } else {
                    let djj = self.a[j * (bw + 1)];
                    *self.at(i, j) = sum / djj;
                }
            }
        }
        for i in 0..n {
            let mut sum = b[i];
            for k in i.saturating_sub(bw)..i {
                sum -= self.a[i * (bw + 1) + (i - k)] * b[k];
            }
            b[i] = sum / self.a[i * (bw + 1)];
        }
        for i in (0..n).rev() {
            let mut sum = b[i];
            for k in i + 1..=(i + bw).min(n - 1) {
                sum -= self.a[k * (bw + 1) + (k - i)] * b[k];
            }
            b[i] = sum / self.a[i * (bw + 1)];
        }
        Some(b)
    }
}

#[cfg(test)]
mod tests {

    use super::*;

    fn arm(h: f64) -> Arm {
        Arm { thickness_m: h, youngs_modulus_pa: 70e9, shear_modulus_pa: 70e9 / 2.6, face_offset_m: 0.5 * h }
    }

    fn model(k_s: f64, k_n: f64) -> EnfInterfaceModel {
        EnfInterfaceModel {
            length_m: 0.12,
            supports_m: [0.01, 0.11],
            load_m: 0.06,
            bond_from_m: 0.0,
            bond_to_m: 0.12,
            bottom: arm(3e-3),
            top: arm(3e-3),
            adhesive_thickness_m: 0.0,
            shear_stiffness_pa_per_m: k_s,
            normal_stiffness_pa_per_m: k_n,
            point_springs: Vec::new(),
        }
    }

    #[test]
    fn a_rigid_interface_is_the_bonded_beam_of_twice_the_thickness() {
        let s = enf_compliance_on_interface(&model(1e17, 1e17)).unwrap();
        let beam = enf_compliance_perfect_bond(0.0, 0.05, 3e-3, 70e9, 70e9 / 2.6);
        let error = s.compliance_m_per_n_per_m / beam - 1.0;
        assert!(
            error.abs() < 0.01,
            "rigid interface {:e} against {beam:e} ({:+.3} %)",
            s.compliance_m_per_n_per_m,
            100.0 * error
        );
    }

    #[test]
    fn a_slipping_interface_leaves_two_beams_bending_side_by_side() {
        let s = enf_compliance_on_interface(&model(0.0, 1e17)).unwrap();
        let (e, g, h, span): (f64, f64, f64, f64) = (70e9, 70e9 / 2.6, 3e-3, 0.1);
        let two = span.powi(3) / (48.0 * 2.0 * e * h.powi(3) / 12.0) + span / (4.0 * 5.0 / 6.0 * g * 2.0 * h);
        let error = s.compliance_m_per_n_per_m / two - 1.0;
        assert!(
            error.abs() < 0.002,
            "slipping interface {:e} against {two:e} ({:+.3} %)",
            s.compliance_m_per_n_per_m,
            100.0 * error
        );
    }

    #[test]
    fn a_soft_interface_lies_between_the_two_limits() {
        let soft = enf_compliance_on_interface(&model(1e9, 5e9)).unwrap().compliance_m_per_n_per_m;
        let rigid = enf_compliance_on_interface(&model(1e17, 1e17)).unwrap().compliance_m_per_n_per_m;
        let slipping = enf_compliance_on_interface(&model(0.0, 5e9)).unwrap().compliance_m_per_n_per_m;
        assert!(rigid < soft && soft < slipping, "{rigid:e} < {soft:e} < {slipping:e}");
    }
}
