//! The soft-bond law: one bond between two discs, evaluated from its kinematic
//! increments. This file is the single source of truth for the bond physics;
//! every engine (native, LAMMPS, LIGGGHTS) calls [`SoftBond::update`].
//!
//! The equations are written out in `docs/soft-bond.md`.

use serde::{Deserialize, Serialize};

use crate::dim;

/// PFC's description leaves open which strength a softening bond breaks at;
/// both readings of `sb_cut` (γ) are available.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BreakRule {
    /// (a) the bond breaks once softened down to γ·σ_t.
    #[default]
    Gamma,
    /// (b) the bond breaks once softened down to (1−γ)·σ_t.
    OneMinusGamma,
}

/// Micro-parameters of the soft bond, SI units (Pa, rad).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SoftBondParams {
    /// E_m, effective modulus (Pa): k_n = E_m/(r_i+r_j).
    pub emod_pa: f64,
    /// K, normal-to-shear stiffness ratio: k_s = k_n/K.
    pub kratio: f64,
    /// m, radius multiplier: r̄ = m·min(r_i, r_j).
    pub rmul: f64,
    /// f_r, reference strength (Pa); the bond tensile strength is f_r/2.
    pub ref_strength_pa: f64,
    /// β = tensile strength / cohesion.
    pub beta: f64,
    /// φ, friction angle of the shear-strength envelope (rad).
    pub friction_angle_rad: f64,
    /// ζ = k_n/k_u; 0 is perfectly brittle.
    pub softening_factor: f64,
    /// γ, see [`BreakRule`].
    pub cut: f64,
    pub break_rule: BreakRule,
}

/// Why a bond changed state.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BondState {
    Intact = 0,
    Softening = 1,
    BrokenTension = 2,
    BrokenShear = 3,
}

impl BondState {
    pub fn is_broken(self) -> bool {
        matches!(self, BondState::BrokenTension | BondState::BrokenShear)
    }
}

/// Constants of one bond, fixed at bonding time.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftBond {
    /// Centre distance at bonding (m): the bond is force-free there.
    pub rest_length_m: f64,
    /// Normal stiffness per unit area k_n (Pa/m).
    pub kn: f64,
    /// Shear stiffness per unit area k_s (Pa/m).
    pub ks: f64,
    /// Bond radius r̄ (m), area A (m²) and second moment I (m⁴).
    pub rbar: f64,
    pub area: f64,
    pub inertia: f64,
    /// Tensile strength σ_t = f_r/2 (Pa).
    pub tensile_strength: f64,
    /// Cohesion c = σ_t/β (Pa).
    pub cohesion: f64,
    pub tan_friction: f64,
    /// Edge stretch at which softening starts, u_t = σ_t/k_n (m).
    pub onset_stretch: f64,
    /// Edge stretch at which the softened strength reaches the break level (m).
    pub break_stretch: f64,
    /// Strength at which a softening bond breaks, γ·σ_t or (1−γ)·σ_t (Pa).
    pub break_strength: f64,
    /// Fraction of the centre distance from i to the bond point: r_i/(r_i+r_j).
    pub lever_i: f64,
}

/// History carried by one bond between steps. Engines that migrate atoms must carry all four.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondHistory {
    /// Accumulated tangential displacement in the local frame (m).
    pub shear_disp: f64,
    /// Accumulated relative rotation θ_j − θ_i (rad).
    pub rotation: f64,
    /// Largest edge stretch reached so far (m): drives softening.
    pub max_edge_stretch: f64,
    pub state: BondState,
}

impl Default for BondHistory {
    fn default() -> Self {
        BondHistory { shear_disp: 0.0, rotation: 0.0, max_edge_stretch: 0.0, state: BondState::Intact }
    }
}

/// What the bond did over one step.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BondResponse {
    /// Normal force, tension positive (N).
    pub normal_force: f64,
    /// Shear force acting on j along the tangent, opposing `shear_disp` (N).
    pub shear_force: f64,
    /// Moment acting on j (N·m); i receives the opposite.
    pub moment: f64,
    /// Edge normal stress σ = F_n/A + |M|·r̄/I, tension positive (Pa).
    pub edge_stress: f64,
    /// Shear stress τ = |F_s|/A (Pa).
    pub shear_stress: f64,
    /// Normal stretch d − d₀ this step (m), kept for the stored-energy sum.
    pub stretch: f64,
}

impl SoftBond {
    /// Bond between discs of radii `ri`, `rj` (m) whose centres are `distance` apart.
    pub fn new(params: &SoftBondParams, ri: f64, rj: f64, distance: f64) -> SoftBond {
        let kn = params.emod_pa / (ri + rj);
        let ks = kn / params.kratio;
        let rbar = params.rmul * ri.min(rj);
        let (area, inertia) = dim::bond_section(rbar);
        let tensile_strength = 0.5 * params.ref_strength_pa;
        let onset_stretch = tensile_strength / kn;
        let break_fraction = match params.break_rule {
            BreakRule::Gamma => params.cut,
            BreakRule::OneMinusGamma => 1.0 - params.cut,
        };
        let break_strength = break_fraction * tensile_strength;
        // The strength falls by k_u = k_n/ζ per unit stretch, so it reaches the break
        // level after (σ_t − σ_break)/k_u = ζ·(σ_t − σ_break)/k_n of extra stretch.
        let break_stretch = onset_stretch + params.softening_factor * (tensile_strength - break_strength) / kn;
        SoftBond {
            rest_length_m: distance,
            kn,
            ks,
            rbar,
            area,
            inertia,
            tensile_strength,
            cohesion: tensile_strength / params.beta,
            tan_friction: params.friction_angle_rad.tan(),
            onset_stretch,
            break_stretch,
            break_strength,
            lever_i: ri / (ri + rj),
        }
    }

    /// Axial force stiffness k_n·A (N/m).
    pub fn normal_stiffness(&self) -> f64 {
        self.kn * self.area
    }

    /// Shear force stiffness k_s·A (N/m).
    pub fn shear_stiffness(&self) -> f64 {
        self.ks * self.area
    }

    /// Bending stiffness k_n·I (N·m/rad).
    pub fn bending_stiffness(&self) -> f64 {
        self.kn * self.inertia
    }

    /// Elastic energy stored in the bond after `update` produced `response` (J):
    /// every force is linear in its displacement, secant-damaged or not.
    pub fn stored_energy(history: &BondHistory, response: &BondResponse) -> f64 {
        0.5 * (response.normal_force * response.stretch
            - response.shear_force * history.shear_disp
            - response.moment * history.rotation)
    }

    /// Softening stiffness k_u = k_n/ζ (Pa/m); infinite for a brittle bond (ζ = 0).
    pub fn softening_stiffness(&self) -> f64 {
        (self.tensile_strength - self.break_strength) / (self.break_stretch - self.onset_stretch)
    }

    /// Edge strength left after the bond has been stretched to `u` (Pa):
    /// σ_t − k_u·(u − u_t) on the softening branch.
    pub fn envelope(&self, u: f64) -> f64 {
        if u <= self.onset_stretch {
            return self.tensile_strength;
        }
        let travelled = (u - self.onset_stretch) / (self.break_stretch - self.onset_stretch);
        self.tensile_strength - (self.tensile_strength - self.break_strength) * travelled.min(1.0)
    }

    /// Advances the bond by one step.
    ///
    /// `distance`: current centre distance (m). `shear_increment`: tangential
    /// displacement of j relative to i at the bond point over the step (m).
    /// `rotation_increment`: (ω_j − ω_i)·Δt (rad).
    /// Returns the new state if the bond changed state this step.
    #[inline(always)]
    pub fn update(
        &self,
        history: &mut BondHistory,
        distance: f64,
        shear_increment: f64,
        rotation_increment: f64,
        response: &mut BondResponse,
    ) -> Option<BondState> {
        if history.state.is_broken() {
            *response = BondResponse::default();
            return None;
        }
        history.shear_disp += shear_increment;
        history.rotation += rotation_increment;
        let stretch = distance - self.rest_length_m;
        let edge_stretch = stretch + history.rotation.abs() * self.rbar;
        let previous = history.state;
        if edge_stretch > history.max_edge_stretch {
            history.max_edge_stretch = edge_stretch;
        }
        let umax = history.max_edge_stretch;
        if umax >= self.break_stretch && umax > self.onset_stretch {
            history.state = BondState::BrokenTension;
            *response = BondResponse::default();
            return Some(history.state);
        }
        // Secant damage: the stiffness that takes the largest stretch to the softened envelope.
        let secant = if umax > self.onset_stretch {
            history.state = BondState::Softening;
            self.envelope(umax) / (self.kn * umax)
        } else {
            1.0
        };
        // Stresses first: F_n/A and |M|·r̄/I follow without dividing by A or I.
        let mean_stress = if stretch > 0.0 { secant } else { 1.0 } * self.kn * stretch;
        let bending_stress = secant * self.kn * history.rotation.abs() * self.rbar;
        let edge_stress = mean_stress + bending_stress;
        let shear_stress = self.ks * history.shear_disp.abs();
        let normal_force = mean_stress * self.area;
        let moment = -secant * self.kn * self.inertia * history.rotation;
        let shear_force = -self.ks * self.area * history.shear_disp;
        let shear_strength = (self.cohesion - mean_stress * self.tan_friction).max(0.0);
        if shear_stress > shear_strength {
            history.state = BondState::BrokenShear;
            *response = BondResponse::default();
            return Some(history.state);
        }
        *response = BondResponse { normal_force, shear_force, moment, edge_stress, shear_stress, stretch };
        (history.state != previous).then_some(history.state)
    }
}
