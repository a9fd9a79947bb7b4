//! The soft-bond law: one bond between two discs, evaluated from its kinematic
//! increments. This file is the single source of truth for the bond physics;
//! every engine (native, LAMMPS, LIGGGHTS) calls [`SoftBond::update`].
//!
//! The equations are written out in `docs/soft-bond.md`.

use serde::{Deserialize, Serialize};

use crate::dim;
use crate::laws::bond_law::BondLaw;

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
    /// κ, optional extension (compression stiffening, near-incompressibility): the
    /// mean normal stress in compression (u_n < 0) is κ·k_n·u_n. Bending keeps k_n.
    /// 1 is the paper's symmetric law; any κ > 0 is accepted.
    #[serde(default = "paper_compression_ratio", skip_serializing_if = "is_paper_compression_ratio")]
    pub compression_ratio: f64,
    /// h ≥ 0, optional extension (large-strain stiffening): in tension (u_n > 0) the
    /// mean normal stress is multiplied by (1 + h·u_n/d₀), on top of the secant damage.
    /// The onset and break stretches do not change, so the bond becomes stiffer *and
    /// stronger* at large strain: the force at the onset of softening rises by the
    /// factor 1 + h·u_t/d₀, the softening branch by 1 + h·u_n/d₀. 0 is the paper's law.
    #[serde(default, skip_serializing_if = "is_paper_tension_stiffening")]
    pub tension_stiffening: f64,
    pub break_rule: BreakRule,
    /// Which law's strength envelope the bond follows (`bond_law.rs`).
    #[serde(default)]
    pub law: BondLaw,
    /// α of the void-growth bond: the envelope is scaled by exp(−α·⟨J̄ − 1⟩).
    /// Ignored by the soft bond.
    #[serde(default)]
    pub dilatation_sensitivity: f64,
}

fn paper_compression_ratio() -> f64 {
    SoftBondParams::PAPER_COMPRESSION_RATIO
}

fn is_paper_compression_ratio(c: &f64) -> bool {
    *c == SoftBondParams::PAPER_COMPRESSION_RATIO
}

fn is_paper_tension_stiffening(h: &f64) -> bool {
    *h == SoftBondParams::PAPER_TENSION_STIFFENING
}

impl SoftBondParams {
    /// `compression_ratio` of the paper's law: the same k_n in tension and compression.
    pub const PAPER_COMPRESSION_RATIO: f64 = 1.0;
    /// `tension_stiffening` of the paper's law: none.
    pub const PAPER_TENSION_STIFFENING: f64 = 0.0;

    /// These parameters with both optional extensions switched off: the paper's law.
    pub fn paper_law(self) -> SoftBondParams {
        SoftBondParams {
            compression_ratio: Self::PAPER_COMPRESSION_RATIO,
            tension_stiffening: Self::PAPER_TENSION_STIFFENING,
            ..self
        }
    }

    /// Whether either optional extension is switched on.
    pub fn has_extensions(&self) -> bool {
        self.compression_ratio != Self::PAPER_COMPRESSION_RATIO
            || self.tension_stiffening != Self::PAPER_TENSION_STIFFENING
    }

    /// Why the optional extensions are out of range, if they are.
    pub fn extensions_error(&self) -> Option<String> {
        if !(self.compression_ratio > 0.0 && self.compression_ratio.is_finite()) {
            return Some(format!("soft bond compression_ratio must be finite and > 0, got {}", self.compression_ratio));
        }
        if !(self.tension_stiffening >= 0.0 && self.tension_stiffening.is_finite()) {
            return Some(format!(
                "soft bond tension_stiffening must be finite and ≥ 0, got {}",
                self.tension_stiffening
            ));
        }
        if !(self.dilatation_sensitivity >= 0.0 && self.dilatation_sensitivity.is_finite()) {
            return Some(format!(
                "bond dilatation_sensitivity must be finite and ≥ 0, got {}",
                self.dilatation_sensitivity
            ));
        }
        None
    }
}

impl SoftBondParams {
    /// The paper's Table 4 adhesive with its Table 1 constants (SI units),
    /// reading (a) of `sb_cut`: the solver's tests' reference bond.
    pub fn table4() -> SoftBondParams {
        SoftBondParams {
            emod_pa: 1.0e6,
            kratio: 3.6,
            rmul: 1.8,
            ref_strength_pa: 2.1e6,
            beta: 0.25,
            friction_angle_rad: 30f64.to_radians(),
            softening_factor: 100.0,
            cut: 0.9,
            compression_ratio: SoftBondParams::PAPER_COMPRESSION_RATIO,
            tension_stiffening: SoftBondParams::PAPER_TENSION_STIFFENING,
            break_rule: BreakRule::Gamma,
            law: BondLaw::Soft,
            dilatation_sensitivity: 0.0,
        }
    }
}

/// Why a bond changed state.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BondState {
    #[default]
    Intact = 0,
    Softening = 1,
    BrokenTension = 2,
    BrokenShear = 3,
}

impl BondState {
    pub fn is_broken(self) -> bool {
        matches!(self, BondState::BrokenTension | BondState::BrokenShear)
    }

    /// The state as VTK frames carry it: 0 intact, 1 softening, 2 broken.
    pub fn frame_code(self) -> u8 {
        match self {
            BondState::Intact => 0,
            BondState::Softening => 1,
            BondState::BrokenTension | BondState::BrokenShear => 2,
        }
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
    /// κ: the mean normal stress in compression is κ·k_n·u_n (1 for the paper's law).
    pub compression_ratio: f64,
    /// h/d₀ (1/m): in tension the mean normal stress is multiplied by 1 + (h/d₀)·u_n.
    pub tension_stiffening_per_m: f64,
    /// The law whose envelope the bond follows, and that law's α.
    pub law: BondLaw,
    pub dilatation_sensitivity: f64,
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
            compression_ratio: params.compression_ratio,
            tension_stiffening_per_m: params.tension_stiffening / distance,
            law: params.law,
            dilatation_sensitivity: params.dilatation_sensitivity,
        }
    }

    /// Whether this bond's strength depends on the dilatation around it.
    pub fn needs_dilatation(&self) -> bool {
        self.law.needs_dilatation() && self.dilatation_sensitivity != 0.0
    }

    /// Axial force stiffness of the paper's law, k_n·A (N/m): what an unbonded
    /// contact between the same discs gets, and what the bond dashpot is scaled by.
    pub fn linear_normal_stiffness(&self) -> f64 {
        self.kn * self.area
    }

    /// Largest tangent stiffness dF_n/du_n the bond can show (N/m), for the critical
    /// timestep: k_n·A·max(κ, 1 + 2h·u_t/d₀). k_n·A for the paper's law.
    ///
    /// Compression and tension are separate branches, so the bound is the larger of
    /// the two, not their product. In compression F_n = κ·k_n·A·u_n. In tension
    /// F_n = s·k_n·A·u_n(1 + h·u_n/d₀), whose tangent s·k_n·A(1 + 2h·u_n/d₀) grows
    /// with u_n ≤ u_max. While intact (u_max ≤ u_t, s = 1) it is largest at u_t.
    /// Past u_t the secant s = σ_env(u_max)/(k_n·u_max) falls faster than the
    /// stiffening rises: s·(1 + 2h·u_max/d₀) = σ_env(u_max)·(1/u_max + 2h/d₀)/k_n
    /// is a product of two positive non-increasing functions, so it never exceeds its
    /// value 1 + 2h·u_t/d₀ at the onset; the loading tangent on the softening branch,
    /// A·(−k_u(1 + h·u/d₀) + σ_env·h/d₀), is smaller still. Using the break stretch
    /// instead of u_t would be safe too, but needlessly small for ductile bonds.
    /// On a bond that never softens in practice (an elastic adherend, u_t huge) any
    /// h > 0 makes this bound, and so the timestep, very conservative: keep h = 0 there.
    pub fn normal_stiffness(&self) -> f64 {
        let tension = 1.0 + 2.0 * self.tension_stiffening_per_m * self.onset_stretch;
        self.kn * self.area * self.compression_ratio.max(tension)
    }

    /// Largest tension over length F/L the bond can show while intact (N/m):
    /// the sideways stiffness its turning force adds, for the critical
    /// timestep. The mean normal stress never exceeds σ_t·(1 + h·u_b/d₀)
    /// (the secant keeps it under the envelope), and below the onset F/L
    /// grows with the stretch, so with L ≥ d₀ + u_t beyond it the bound is
    /// σ_t·(1 + h·u_b/d₀)·A/(d₀ + u_t). Compression turns it negative, which
    /// only softens.
    pub fn largest_tension_over_length(&self) -> f64 {
        let longest_stretch = self.break_stretch.max(self.onset_stretch);
        let stiffening = 1.0 + self.tension_stiffening_per_m * longest_stretch;
        self.tensile_strength * stiffening * self.area / (self.rest_length_m + self.onset_stretch)
    }

    /// Shear force stiffness k_s·A (N/m).
    pub fn shear_stiffness(&self) -> f64 {
        self.ks * self.area
    }

    /// Bending stiffness k_n·I (N·m/rad).
    pub fn bending_stiffness(&self) -> f64 {
        self.kn * self.inertia
    }

    /// Elastic energy stored in the bond after `update` produced `response` (J): the
    /// work the forces give back on unloading along the current (secant) branch.
    ///
    /// Shear, bending and compression are linear in their displacements, so each
    /// stores ½·force·displacement. With tension stiffening the axial force is
    /// F_n = s·k_n·A·u(1 + x), x = h·u/d₀, and the exact integral
    /// ∫₀ᵘ s·k_n·A·v(1 + h·v/d₀)dv = s·k_n·A(u²/2 + h·u³/(3d₀)) = ½·F_n·u·(1 + 2x/3)/(1 + x).
    /// No approximation: for h = 0 it is ½·F_n·u, bit for bit as before.
    #[inline(always)]
    pub fn stored_energy(&self, history: &BondHistory, response: &BondResponse) -> f64 {
        let mut axial_work = response.normal_force * response.stretch;
        if response.stretch > 0.0 && self.tension_stiffening_per_m != 0.0 {
            let x = self.tension_stiffening_per_m * response.stretch;
            axial_work *= (1.0 + 2.0 * x / 3.0) / (1.0 + x);
        }
        0.5 * (axial_work - response.shear_force * history.shear_disp - response.moment * history.rotation)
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
        self.envelope_past_onset(u)
    }

    /// [`envelope`](Self::envelope) for `u` past the onset, without the jump.
    #[inline(always)]
    fn envelope_past_onset(&self, u: f64) -> f64 {
        let travelled = (u - self.onset_stretch) / (self.break_stretch - self.onset_stretch);
        self.tensile_strength - (self.tensile_strength - self.break_strength) * travelled.min(1.0)
    }

    /// Advances the bond by one step.
    ///
    /// `distance`: current centre distance (m). `shear_increment`: tangential
    /// displacement of j relative to i at the bond point over the step (m).
    /// `rotation_increment`: (ω_j − ω_i)·Δt (rad). `local_dilatation`: J̄ − 1
    /// of the two discs, read only by laws that [`need it`](Self::needs_dilatation).
    /// Returns the new state if the bond changed state this step.
    #[inline(always)]
    pub fn update(
        &self,
        history: &mut BondHistory,
        distance: f64,
        shear_increment: f64,
        rotation_increment: f64,
        local_dilatation: f64,
        response: &mut BondResponse,
    ) -> Option<BondState> {
        if history.state.is_broken() {
            *response = BondResponse::default();
            return None;
        }
        let previous = history.state;
        // A law scales the envelope by s in stress and stretch. The soft bond
        // skips the division (s = 1): it sits on the hot path of every bond.
        // A bond not yet past its onset is stepped without the secant damage's
        // two divisions, and again in full only if it got past it in the
        // step, as the bond lanes do: the same bits either way.
        (*history, *response) = if self.law == BondLaw::Soft {
            let quick = (history.max_edge_stretch <= self.onset_stretch)
                .then(|| self.advance::<false, false>(*history, distance, shear_increment, rotation_increment, 1.0))
                .filter(|(after, _)| after.max_edge_stretch <= self.onset_stretch);
            quick.unwrap_or_else(|| {
                self.advance::<false, true>(*history, distance, shear_increment, rotation_increment, 1.0)
            })
        } else {
            let scale = self.law.strength_scale(self.dilatation_sensitivity, local_dilatation);
            self.advance::<true, true>(*history, distance, shear_increment, rotation_increment, scale)
        };
        (history.state != previous).then_some(history.state)
    }

    /// One step of a bond that is not broken yet: the history after it and
    /// the response, zero if the bond broke. `SCALED`: damage runs on the
    /// edge stretch over `strength_scale` (laws other than the soft bond).
    /// `MAY_SOFTEN` false skips the two divisions of the secant damage: for
    /// a bond that was intact, whose step is done again with `MAY_SOFTEN`
    /// if its state says it softened in it. Every other bond gets the bits
    /// it gets with `MAY_SOFTEN`.
    ///
    /// Every choice in it is a select, not a jump: whether a bond stretches
    /// further, softens, is in tension or breaks is a coin toss across a
    /// loaded specimen. A loop of it over bonds laid out in columns then
    /// compiles to packed instructions, several bonds at a time, with the
    /// bits of one bond at a time (`bond_lanes.rs`).
    #[inline(always)]
    pub fn advance<const SCALED: bool, const MAY_SOFTEN: bool>(
        &self,
        history: BondHistory,
        distance: f64,
        shear_increment: f64,
        rotation_increment: f64,
        strength_scale: f64,
    ) -> (BondHistory, BondResponse) {
        let shear_disp = history.shear_disp + shear_increment;
        let rotation = history.rotation + rotation_increment;
        let stretch = distance - self.rest_length_m;
        let mut edge_stretch = stretch + rotation.abs() * self.rbar;
        if SCALED {
            edge_stretch /= strength_scale;
        }
        let reached = history.max_edge_stretch;
        let umax = if edge_stretch > reached { edge_stretch } else { reached };
        let softening = umax > self.onset_stretch;
        let broken_in_tension = umax >= self.break_stretch && softening;
        // Secant damage: the stiffness that takes the largest stretch to the softened envelope.
        let secant = if MAY_SOFTEN && softening { self.envelope_past_onset(umax) / (self.kn * umax) } else { 1.0 };
        // Stresses first: F_n/A and |M|·r̄/I follow without dividing by A or I.
        // The optional extensions act on the mean stress only: κ in compression,
        // (1 + h·u_n/d₀) in tension (both exactly 1 for the paper's law).
        let tension_stress = secant * self.kn * stretch * (1.0 + self.tension_stiffening_per_m * stretch);
        let compression_stress = self.compression_ratio * self.kn * stretch;
        let mean_stress = if stretch > 0.0 { tension_stress } else { compression_stress };
        let bending_stress = secant * self.kn * rotation.abs() * self.rbar;
        let edge_stress = mean_stress + bending_stress;
        let shear_stress = self.ks * shear_disp.abs();
        let normal_force = mean_stress * self.area;
        let moment = -secant * self.kn * self.inertia * rotation;
        let shear_force = -self.ks * self.area * shear_disp;
        let shear_strength = (self.cohesion - mean_stress * self.tan_friction).max(0.0);
        // Tension is checked first: a bond past its break stretch broke in tension.
        let broken_in_shear = shear_stress > shear_strength && !broken_in_tension;
        let state = if broken_in_tension {
            BondState::BrokenTension
        } else if broken_in_shear {
            BondState::BrokenShear
        } else if softening {
            BondState::Softening
        } else {
            history.state
        };
        let intact = |x: f64| if broken_in_tension || broken_in_shear { 0.0 } else { x };
        (
            BondHistory { shear_disp, rotation, max_edge_stretch: umax, state },
            BondResponse {
                normal_force: intact(normal_force),
                shear_force: intact(shear_force),
                moment: intact(moment),
                edge_stress: intact(edge_stress),
                shear_stress: intact(shear_stress),
                stretch: intact(stretch),
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RI: f64 = 1.0e-4;
    const RJ: f64 = 1.3e-4;

    fn extended(c: f64, h: f64) -> SoftBondParams {
        SoftBondParams { compression_ratio: c, tension_stiffening: h, ..SoftBondParams::table4() }
    }

    /// One step from a fresh bond to normal stretch `u`, shear `s` and rotation `th`.
    fn one_step(b: &SoftBond, u: f64, s: f64, th: f64) -> (BondHistory, BondResponse, Option<BondState>) {
        let mut h = BondHistory::default();
        let mut r = BondResponse::default();
        let changed = b.update(&mut h, b.rest_length_m + u, s, th, 0.0, &mut r);
        (h, r, changed)
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(f64::MIN_POSITIVE)
    }

    /// `update` steps a bond short of its onset without the secant damage;
    /// over a walk that crosses the onset in tension, bending and shear, and
    /// breaks, every step must give the bits of the full step.
    #[test]
    fn update_gives_the_bits_of_the_full_step_on_both_sides_of_the_onset() {
        let b = SoftBond::new(&extended(1.0, 0.0), RI, RJ, RI + RJ);
        let (mut h, mut full) = (BondHistory::default(), BondHistory::default());
        let mut r = BondResponse::default();
        let mut quick_steps = 0;
        for k in 0..4000 {
            let t = k as f64 / 4000.0;
            let stretch = b.break_stretch * 1.2 * t * (1.0 + 0.3 * (40.0 * t).sin());
            let (shear, turn) = (1e-3 * b.onset_stretch * (23.0 * t).cos(), 1e-4 * (17.0 * t).sin());
            quick_steps += (h.max_edge_stretch <= b.onset_stretch) as usize;
            b.update(&mut h, b.rest_length_m + stretch, shear, turn, 0.0, &mut r);
            let (after, response) = b.advance::<false, true>(full, b.rest_length_m + stretch, shear, turn, 1.0);
            let bits = |h: &BondHistory| [h.shear_disp, h.rotation, h.max_edge_stretch].map(f64::to_bits);
            assert_eq!((bits(&h), h.state), (bits(&after), after.state), "step {k}");
            let forces = |r: &BondResponse| [r.normal_force, r.shear_force, r.moment, r.stretch].map(f64::to_bits);
            assert_eq!(forces(&r), forces(&response), "step {k}");
            full = after;
            if full.state.is_broken() {
                break;
            }
        }
        assert!(full.state.is_broken(), "the walk must reach the break");
        assert!(quick_steps > 100 && h.max_edge_stretch > b.onset_stretch, "the walk must cross the onset");
    }

    #[test]
    fn a_compressed_bond_pushes_back_with_c_times_the_normal_stiffness() {
        let c = 5.0;
        let b = SoftBond::new(&extended(c, 2.0), RI, RJ, RI + RJ);
        for target in [-1e-9, -0.3 * b.onset_stretch, -2.0 * b.onset_stretch] {
            let (_, r, _) = one_step(&b, target, 0.0, 0.0);
            let u = r.stretch; // d − d₀, as the bond computes it
            assert!(close(u, target, 1e-6));
            assert!(close(r.normal_force, c * b.kn * b.area * u, 1e-14), "u = {u}: {}", r.normal_force);
            assert!(close(r.edge_stress, c * b.kn * u, 1e-14));
        }
        // Bending keeps k_n: a pure rotation gives the paper's moment whatever c and h are.
        let th = 1e-4;
        let (_, r, _) = one_step(&b, 0.0, 0.0, th);
        assert!(close(r.moment, -b.kn * b.inertia * th, 1e-14));
    }

    #[test]
    fn a_stretched_bond_stiffens_by_one_plus_h_times_the_strain() {
        let h = 2.0;
        let b = SoftBond::new(&extended(5.0, h), RI, RJ, RI + RJ);
        let paper = SoftBond::new(&SoftBondParams::table4(), RI, RJ, RI + RJ);
        // The extensions leave onset and break stretches where they were.
        assert_eq!((b.onset_stretch, b.break_stretch), (paper.onset_stretch, paper.break_stretch));
        for target in [1e-9, 0.3 * b.onset_stretch, 0.999 * b.onset_stretch] {
            let (hist, r, _) = one_step(&b, target, 0.0, 0.0);
            let u = r.stretch;
            assert_eq!(hist.state, BondState::Intact);
            let expected = b.kn * b.area * u * (1.0 + h * u / b.rest_length_m);
            assert!(close(r.normal_force, expected, 1e-14), "u = {u}: {} vs {expected}", r.normal_force);
        }
        // On the softening branch the secant damage applies on top of the stiffening.
        let (hist, r, _) = one_step(&b, 3.0 * b.onset_stretch, 0.0, 0.0);
        let u = r.stretch;
        assert_eq!(hist.state, BondState::Softening);
        let secant = b.envelope(u) / (b.kn * u);
        assert!(close(r.normal_force, secant * b.kn * b.area * u * (1.0 + h * u / b.rest_length_m), 1e-14));
    }

    #[test]
    fn the_paper_defaults_give_bit_identical_responses() {
        let b = SoftBond::new(&SoftBondParams::table4(), RI, RJ, RI + RJ);
        assert_eq!((b.compression_ratio, b.tension_stiffening_per_m), (1.0, 0.0));
        assert_eq!(b.normal_stiffness(), b.kn * b.area);
        let ut = b.onset_stretch;
        let states = [
            (0.4 * ut, 1e-9, 2e-4),
            (-0.7 * ut, -3e-9, -1e-4),
            (0.0, 2e-9, 0.0),
            (2.5 * ut, 0.0, 1e-5),
            (-5.0 * ut, 1e-8, 3e-4),
        ];
        for (target, s, th) in states {
            let (hist, r, _) = one_step(&b, target, s, th);
            let u = (b.rest_length_m + target) - b.rest_length_m;
            // The paper's law, written out as it was before the extensions.
            let umax = (u + th.abs() * b.rbar).max(0.0);
            let secant = if umax > ut { b.envelope(umax) / (b.kn * umax) } else { 1.0 };
            let mean = if u > 0.0 { secant } else { 1.0 } * b.kn * u;
            let before = BondResponse {
                normal_force: mean * b.area,
                shear_force: -b.ks * b.area * s,
                moment: -secant * b.kn * b.inertia * th,
                edge_stress: mean + secant * b.kn * th.abs() * b.rbar,
                shear_stress: b.ks * s.abs(),
                stretch: u,
            };
            assert_eq!(r, before, "state (u, s, θ) = ({u}, {s}, {th})");
            let energy =
                0.5 * (r.normal_force * r.stretch - r.shear_force * hist.shear_disp - r.moment * hist.rotation);
            assert_eq!(b.stored_energy(&hist, &r).to_bits(), energy.to_bits());
        }
    }

    #[test]
    fn stored_energy_is_the_work_of_the_stiffened_axial_force() {
        for (c, h) in [(5.0, 2.0), (0.5, 30.0)] {
            let b = SoftBond::new(&extended(c, h), RI, RJ, RI + RJ);
            for target in [0.9 * b.onset_stretch, -0.9 * b.onset_stretch, 4.0 * b.onset_stretch] {
                // Drive the bond there in small steps (softening, if any, happens on the way),
                // then integrate the force back down to zero along the current branch.
                let mut hist = BondHistory::default();
                let mut r = BondResponse::default();
                let n = 20_000;
                for k in 1..=n {
                    b.update(&mut hist, b.rest_length_m + target * k as f64 / n as f64, 0.0, 0.0, 0.0, &mut r);
                }
                let stored = b.stored_energy(&hist, &r);
                let mut probe = hist;
                let mut work = 0.0;
                let mut previous = r.normal_force;
                for k in (0..n).rev() {
                    let mut q = BondResponse::default();
                    b.update(&mut probe, b.rest_length_m + target * k as f64 / n as f64, 0.0, 0.0, 0.0, &mut q);
                    work += 0.5 * (previous + q.normal_force) * target / n as f64;
                    previous = q.normal_force;
                }
                assert!(close(stored, work, 1e-7), "c = {c}, h = {h}, u = {target}: {stored} vs {work}");
            }
        }
    }

    #[test]
    fn normal_stiffness_bounds_every_tangent_the_bond_shows() {
        for (c, h) in [(5.0, 2.0), (1.0, 200.0), (0.5, 0.0)] {
            let b = SoftBond::new(&extended(c, h), RI, RJ, RI + RJ);
            let k = b.normal_stiffness();
            let expected = b.kn * b.area * c.max(1.0 + 2.0 * h * b.onset_stretch / b.rest_length_m);
            assert!(close(k, expected, 1e-14));
            // Tangents on loading and on unloading from several maximum stretches.
            let top = b.break_stretch;
            let mut worst: f64 = 0.0;
            for m in 1..=200 {
                let umax = top * m as f64 / 201.0;
                let mut hist = BondHistory::default();
                let mut r = BondResponse::default();
                b.update(&mut hist, b.rest_length_m + umax, 0.0, 0.0, 0.0, &mut r);
                for u in [-umax, -0.5 * umax, 0.25 * umax, 0.5 * umax, umax] {
                    let du = 1e-6 * umax;
                    let (mut h1, mut h2) = (hist, hist);
                    let (mut r1, mut r2) = (BondResponse::default(), BondResponse::default());
                    b.update(&mut h1, b.rest_length_m + u - du, 0.0, 0.0, 0.0, &mut r1);
                    b.update(&mut h2, b.rest_length_m + u, 0.0, 0.0, 0.0, &mut r2);
                    if !h2.state.is_broken() {
                        worst = worst.max((r2.normal_force - r1.normal_force) / du);
                    }
                }
            }
            assert!(worst <= k * (1.0 + 1e-5), "c = {c}, h = {h}: tangent {worst:e} above the bound {k:e}");
            assert!(worst >= 0.9 * k, "c = {c}, h = {h}: the bound {k:e} is loose ({worst:e})");
        }
    }

    #[test]
    fn a_void_growth_bond_in_dilated_surroundings_softens_at_its_scaled_strength() {
        let (alpha, dilatation): (f64, f64) = (0.4, 0.75);
        let s = (-alpha * dilatation).exp();
        let params =
            SoftBondParams { law: BondLaw::VoidGrowth, dilatation_sensitivity: alpha, ..SoftBondParams::table4() };
        let b = SoftBond::new(&params, RI, RJ, RI + RJ);
        let paper = SoftBond::new(&SoftBondParams::table4(), RI, RJ, RI + RJ);
        // Pull both to 30 onset stretches in small steps; record the peak edge stress and where it was.
        let peak = |bond: &SoftBond, around: f64| {
            let (mut hist, mut r, mut best) = (BondHistory::default(), BondResponse::default(), (0.0f64, 0.0));
            for k in 1..=30_000 {
                let u = 30.0 * bond.onset_stretch * k as f64 / 30_000.0;
                bond.update(&mut hist, bond.rest_length_m + u, 0.0, 0.0, around, &mut r);
                if r.edge_stress > best.0 {
                    best = (r.edge_stress, u);
                }
            }
            (best, hist.state)
        };
        let ((strength, at), _) = peak(&b, dilatation);
        assert!(close(strength, s * b.tensile_strength, 1e-3), "{strength} vs {}", s * b.tensile_strength);
        assert!(close(at, s * b.onset_stretch, 2e-3), "peak at {at}, expected {}", s * b.onset_stretch);
        // Compressed surroundings (J < 1) leave the envelope alone; so does the soft bond whatever it is told.
        assert_eq!(peak(&b, -0.3), peak(&b, 0.0));
        assert_eq!(peak(&paper, dilatation), peak(&paper, 0.0));
        assert!(close(peak(&b, 0.0).0 .0, b.tensile_strength, 1e-9));
        // The bond breaks once its scaled stretch reaches the break stretch: at s × the paper's.
        let (_, state) = peak(&b, dilatation);
        assert!(state.is_broken() && 30.0 * b.onset_stretch > s * b.break_stretch);
    }

    #[test]
    fn out_of_range_extensions_are_named() {
        assert!(SoftBondParams::table4().extensions_error().is_none());
        assert!(!SoftBondParams::table4().has_extensions());
        assert!(extended(5.0, 2.0).has_extensions());
        assert_eq!(extended(5.0, 2.0).paper_law(), SoftBondParams::table4());
        assert!(extended(0.0, 0.0).extensions_error().unwrap().contains("compression_ratio"));
        assert!(extended(1.0, -1.0).extensions_error().unwrap().contains("tension_stiffening"));
        assert!(extended(f64::NAN, 0.0).extensions_error().is_some());
    }
}
