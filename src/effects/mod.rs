//! Candidate unmodelled effects: model extensions that the calibrated soft-bond
//! model leaves out, each with one parameter, for the gap diagnosis to switch
//! on. One file per effect behind [`Effect`], registered by name in
//! [`REGISTRY`]; a new effect is one more file and one more line.
//!
//! An effect edits the scene a virtual test has built, before the timestep is
//! chosen: bond micro-parameters (including the soft-bond law's optional
//! compression ratio and tension stiffening, `docs/soft-bond.md`) or the
//! particles themselves. Engines only ever see the edited scene, so every
//! effect runs on every engine. Which bond material plays which part is
//! [`crate::specimen::BondRole`].

pub mod adherend_plasticity;
pub mod compression_stiffening;
pub mod interface_degradation;
pub mod large_strain_stiffening;
pub mod strain_rate;
pub mod voids;

mod effect;

pub use effect::{adhesive_materials, materials_in, Effect, EffectParameter, EffectSite};

use crate::scene::Scene;

pub const REGISTRY: &[&dyn Effect] = &[
    &compression_stiffening::CompressionStiffening,
    &adherend_plasticity::AdherendPlasticity,
    &strain_rate::StrainRate,
    &voids::Voids,
    &interface_degradation::InterfaceDegradation,
    &large_strain_stiffening::LargeStrainStiffening,
];

pub fn names() -> Vec<&'static str> {
    REGISTRY.iter().map(|e| e.name()).collect()
}

pub fn find(name: &str) -> Result<&'static dyn Effect, EffectError> {
    REGISTRY
        .iter()
        .copied()
        .find(|e| e.name() == name)
        .ok_or_else(|| EffectError::Unknown { name: name.into(), known: names().join(", ") })
}

#[derive(Debug, thiserror::Error)]
pub enum EffectError {
    #[error("unknown effect `{name}`; known effects: {known}")]
    Unknown { name: String, known: String },
    #[error("`{0}`: expected NAME=VALUE, e.g. compression_stiffening=8")]
    Syntax(String),
    #[error("effect `{name}`: `{value}` is not a number")]
    NotANumber { name: String, value: String },
    #[error("effect `{name}`: {parameter} = {value} {unit} is outside its range [{min}, {max}]")]
    OutOfRange { name: String, parameter: &'static str, value: f64, unit: &'static str, min: f64, max: f64 },
    #[error("effect `{0}` is given twice")]
    Repeated(String),
}

/// The effects switched on for a run, each at its value; empty is the base model.
#[derive(Clone, Default)]
pub struct EffectSet {
    pub active: Vec<(&'static dyn Effect, f64)>,
}

impl std::fmt::Debug for EffectSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.describe())
    }
}

impl EffectSet {
    pub fn none() -> EffectSet {
        EffectSet::default()
    }

    pub fn single(effect: &'static dyn Effect, value: f64) -> EffectSet {
        EffectSet { active: vec![(effect, value)] }
    }

    /// `NAME=VALUE[,NAME=VALUE]`, every value checked against its range.
    pub fn parse(spec: &str) -> Result<EffectSet, EffectError> {
        let mut set = EffectSet::none();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (name, value) = item.split_once('=').ok_or_else(|| EffectError::Syntax(item.into()))?;
            let (name, value) = (name.trim(), value.trim());
            let effect = find(name)?;
            let value: f64 = value
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| EffectError::NotANumber { name: name.into(), value: value.into() })?;
            if set.active.iter().any(|(e, _)| e.name() == name) {
                return Err(EffectError::Repeated(name.into()));
            }
            set.push(effect, value)?;
        }
        Ok(set)
    }

    pub fn push(&mut self, effect: &'static dyn Effect, value: f64) -> Result<(), EffectError> {
        let p = effect.parameter();
        if !(value >= p.min && value <= p.max) {
            return Err(EffectError::OutOfRange {
                name: effect.name().into(),
                parameter: p.name,
                value,
                unit: p.unit,
                min: p.min,
                max: p.max,
            });
        }
        self.active.push((effect, value));
        Ok(())
    }

    pub fn is_empty(&self) -> bool {
        self.active.is_empty()
    }

    /// `name=value,...`, the form `parse` reads; `none` when empty.
    pub fn describe(&self) -> String {
        self.joined(|e, v| format!("{}={v}", e.name()))
    }

    /// [`describe`](Self::describe) with each effect's revision where it is
    /// past the first: the identity of the effects for a run cache.
    pub fn cache_key(&self) -> String {
        self.joined(|e, v| match e.revision() {
            1 => format!("{}={v}", e.name()),
            r => format!("{}={v}@r{r}", e.name()),
        })
    }

    /// The active effects, each written by `tag`, comma-separated; "none" without any.
    fn joined(&self, tag: impl Fn(&dyn Effect, f64) -> String) -> String {
        if self.active.is_empty() {
            return "none".into();
        }
        self.active.iter().map(|(e, v)| tag(*e, *v)).collect::<Vec<_>>().join(",")
    }

    pub fn apply(&self, scene: &mut Scene, site: &EffectSite) {
        for (effect, value) in &self.active {
            effect.apply(*value, scene, site);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cache_key_carries_a_revision_past_the_first_and_the_description_does_not() {
        let set = EffectSet::parse("compression_stiffening=8,adherend_plasticity=60").unwrap();
        assert_eq!(set.describe(), "compression_stiffening=8,adherend_plasticity=60");
        assert_eq!(set.cache_key(), "compression_stiffening=8,adherend_plasticity=60@r3");
        assert_eq!(EffectSet::none().cache_key(), "none");
    }

    #[test]
    fn parse_reads_names_and_values_and_refuses_bad_input() {
        let set = EffectSet::parse("compression_stiffening=8, voids=0.1").unwrap();
        assert_eq!(set.describe(), "compression_stiffening=8,voids=0.1");
        assert!(EffectSet::parse("").unwrap().is_empty());
        let unknown = EffectSet::parse("squeeze=2").unwrap_err().to_string();
        assert!(unknown.contains("squeeze") && unknown.contains("compression_stiffening"), "{unknown}");
        let range = EffectSet::parse("voids=0.9").unwrap_err().to_string();
        assert!(range.contains("void_fraction") && range.contains("0.9"), "{range}");
        assert!(EffectSet::parse("voids").unwrap_err().to_string().contains("NAME=VALUE"));
        assert!(EffectSet::parse("voids=x").unwrap_err().to_string().contains("not a number"));
        assert!(EffectSet::parse("voids=0.1,voids=0.2").unwrap_err().to_string().contains("twice"));
    }

    #[test]
    fn every_effect_has_a_name_a_unit_and_a_range_holding_its_neutral_and_screening_values() {
        for effect in REGISTRY {
            let p = effect.parameter();
            assert!(!effect.name().is_empty() && !p.name.is_empty() && !p.unit.is_empty());
            assert!(p.min < p.max, "{}", effect.name());
            assert!((p.min..=p.max).contains(&p.neutral), "{}", effect.name());
            assert!((p.min..=p.max).contains(&p.screening) && p.screening != p.neutral, "{}", effect.name());
            // The detectable range lies in the range and excludes neutral: the base model is not detectably different from itself.
            let (lo, hi) = p.detectable;
            assert!(p.min <= lo && lo <= hi && hi <= p.max, "{}", effect.name());
            assert!(!(lo < p.neutral && p.neutral < hi) && (lo != p.neutral || hi != p.neutral), "{}", effect.name());
        }
    }
}
