//! Adherend materials (data/adherends.toml) and their hexagonal lattices: the
//! bond micro-parameters that give a packing of equal discs the material's E
//! and ν, by inverting the lattice solution of docs/hexagonal-lattice.md.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use native_dem::laws::{BondLaw, BreakRule, SoftBondParams};

pub const ADHERENDS_TOML: &str = include_str!("../data/adherends.toml");

/// How the adhesive lets go of this adherend (paper Table 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "failure", rename_all = "lowercase", deny_unknown_fields)]
pub enum Interface {
    /// The interface is as strong as the adhesive: its bonds are the adhesive's soft bonds.
    Cohesive,
    /// Linear, brittle parallel bonds with the measured interfacial strengths.
    Adhesive { normal_strength_mpa: f64, shear_strength_mpa: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdherendMaterial {
    pub description: String,
    pub youngs_modulus_gpa: f64,
    pub poisson_ratio: f64,
    pub density_kg_m3: f64,
    #[serde(default)]
    pub tensile_strength_mpa: Option<f64>,
    pub interface: Interface,
}

#[derive(Debug, thiserror::Error)]
pub enum AdherendError {
    #[error("unknown adherend material `{name}`; known: {known}")]
    Unknown { name: String, known: String },
    #[error("adherend Poisson's ratio {0} is outside what a hexagonal lattice of bonded discs reaches (−1 < ν < 1/3)")]
    PoissonOutOfRange(f64),
    #[error("adherend Young's modulus must be positive, got {0} Pa")]
    NonPositiveModulus(f64),
}

pub fn materials() -> BTreeMap<String, AdherendMaterial> {
    toml::from_str(ADHERENDS_TOML).expect("the embedded adherends parse")
}

pub fn material(name: &str) -> Result<AdherendMaterial, AdherendError> {
    let all = materials();
    all.get(name).cloned().ok_or_else(|| AdherendError::Unknown {
        name: name.into(),
        known: all.keys().cloned().collect::<Vec<_>>().join(", "),
    })
}

/// What a joint's parameters may change in its adherends' catalogue values.
/// The joint configuration implements it: the config module looks adherend
/// names up here to check them, so this module must not depend on it back.
pub trait AdherendOverrides {
    /// A Young's modulus in GPa that replaces both adherends' own.
    fn modulus_override_gpa(&self) -> Option<f64>;
}

/// The adherend `name` of a joint, with the joint's modulus override applied
/// (`joint.adherend_modulus_gpa`, the thickness study's adherend stiffness).
pub fn joint_material(joint: &impl AdherendOverrides, name: &str) -> Result<AdherendMaterial, AdherendError> {
    let mut m = material(name)?;
    if let Some(e) = joint.modulus_override_gpa() {
        m.youngs_modulus_gpa = e;
    }
    Ok(m)
}

/// The lattice bonds' reference strength over E. Their tensile strength is
/// half of it, a 5 % stretch: far beyond any strain an elastic adherend
/// reaches in a joint test, so the adherend never breaks. It must not be
/// larger: the integrator bounds each disc's rotational inertia by the
/// longest stretch its bonds can reach intact: at 1000·E that scaled the
/// arms' discs' inertia some 10⁵ times, they could not turn in time, and a
/// DCB or ENF bent as a stiff, ringing structure, far from quasi-static
/// (docs/joints.md).
const ELASTIC_STRENGTH_FACTOR: f64 = 0.1;

/// Bond parameters (radius multiplier 1) that give a hexagonal packing the
/// plane-stress modulus `e_pa` and Poisson's ratio `nu`:
/// K = k_n/k_s = (1+ν)/(1−3ν) and E_m = E·(3K+1)/(2√3·(K+1)).
pub fn lattice_bond(e_pa: f64, nu: f64) -> Result<SoftBondParams, AdherendError> {
    if !(e_pa > 0.0) {
        return Err(AdherendError::NonPositiveModulus(e_pa));
    }
    if !(nu > -1.0 && nu < 1.0 / 3.0) {
        return Err(AdherendError::PoissonOutOfRange(nu));
    }
    let kratio = (1.0 + nu) / (1.0 - 3.0 * nu);
    let emod_pa = e_pa * (3.0 * kratio + 1.0) / (2.0 * 3f64.sqrt() * (kratio + 1.0));
    Ok(SoftBondParams {
        emod_pa,
        kratio,
        rmul: 1.0,
        ref_strength_pa: ELASTIC_STRENGTH_FACTOR * e_pa,
        beta: 1.0,
        friction_angle_rad: 0.0,
        softening_factor: 0.0,
        cut: 0.0,
        compression_ratio: SoftBondParams::PAPER_COMPRESSION_RATIO,
        tension_stiffening: SoftBondParams::PAPER_TENSION_STIFFENING,
        break_rule: BreakRule::Gamma,
        law: BondLaw::Soft,
        dilatation_sensitivity: 0.0,
    })
}

impl AdherendMaterial {
    pub fn lattice_bond(&self) -> Result<SoftBondParams, AdherendError> {
        lattice_bond(self.youngs_modulus_gpa * 1e9, self.poisson_ratio)
    }
}

/// The interface bond between the adhesive (soft bond `adhesive`) and an
/// adherend: the adhesive's own bond for cohesive failure; for adhesive
/// failure a parallel bond (linear to a brittle break, ζ = 0) of the
/// adhesive's stiffness with the measured normal and shear strengths.
pub fn interface_bond(adhesive: &SoftBondParams, interface: &Interface) -> SoftBondParams {
    match interface {
        Interface::Cohesive => *adhesive,
        Interface::Adhesive { normal_strength_mpa, shear_strength_mpa } => SoftBondParams {
            // The soft bond's tensile strength is half its reference strength.
            ref_strength_pa: 2.0 * normal_strength_mpa * 1e6,
            beta: normal_strength_mpa / shear_strength_mpa,
            softening_factor: 0.0,
            // Adhesion to the surface does not grow voids: a fixed envelope.
            law: BondLaw::Soft,
            dilatation_sensitivity: 0.0,
            ..*adhesive
        },
    }
}
