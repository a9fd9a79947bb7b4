//! Random packings made once per process and reused. A packing is a pure
//! function of its spec, and a diagnosis, a calibration or a study runs the
//! same specimen (size, radii, porosity, seed) many times over with other bond
//! parameters or effects. Packing is most of a short run's set-up: 0.17 s of
//! the 0.2 s before the case study's 1 s UT takes its first step.

use std::sync::{Arc, Mutex, MutexGuard};

use native_dem::packing::{self, ExpansiveSpec, Packing};

/// Packings kept at most; the oldest goes first. A diagnosis uses one per
/// test and seed, a few dozen at most.
const KEPT: usize = 64;

type Key = [u64; 6];

static KEPT_PACKINGS: Mutex<Vec<(Key, Arc<Packing>)>> = Mutex::new(Vec::new());

fn key(spec: &ExpansiveSpec) -> Key {
    // Destructured, so that a field added to the spec cannot be left out of the key.
    let ExpansiveSpec { width_m, height_m, rmin_m, rmax_m, porosity, seed } = *spec;
    [width_m.to_bits(), height_m.to_bits(), rmin_m.to_bits(), rmax_m.to_bits(), porosity.to_bits(), seed]
}

fn kept() -> MutexGuard<'static, Vec<(Key, Arc<Packing>)>> {
    // The list stays whole if a thread panicked while holding it: entries are pushed whole.
    KEPT_PACKINGS.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// [`packing::expansive`] of `spec`, made at its first request in this process.
pub fn expansive(spec: &ExpansiveSpec) -> Arc<Packing> {
    let k = key(spec);
    if let Some((_, found)) = kept().iter().find(|(q, _)| *q == k) {
        return found.clone();
    }
    // Made outside the lock: other specimens' runs go on meanwhile.
    let made = Arc::new(packing::expansive(spec));
    let mut list = kept();
    if let Some((_, first)) = list.iter().find(|(q, _)| *q == k) {
        return first.clone();
    }
    if list.len() == KEPT {
        list.remove(0);
    }
    list.push((k, made.clone()));
    made
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(seed: u64) -> ExpansiveSpec {
        ExpansiveSpec { width_m: 4e-3, height_m: 2e-3, rmin_m: 1e-4, rmax_m: 1.33e-4, porosity: 0.12, seed }
    }

    #[test]
    fn a_kept_packing_is_the_one_a_fresh_call_makes_and_each_spec_has_its_own() {
        let first = expansive(&spec(7));
        let again = expansive(&spec(7));
        assert!(Arc::ptr_eq(&first, &again), "the second request made the packing again");
        let fresh = packing::expansive(&spec(7));
        assert_eq!(first.position, fresh.position);
        assert_eq!(first.radius, fresh.radius);
        let other = expansive(&spec(8));
        assert_ne!(other.position, first.position, "another seed got the same packing");
        let wider = expansive(&ExpansiveSpec { width_m: 5e-3, ..spec(7) });
        assert!(!Arc::ptr_eq(&wider, &first) && wider.radius.len() > first.radius.len());
    }
}
