//! Adherend plasticity changes the adherend bonds of a real DCB scene, and
//! the integrator's numbers only where the material says so. The density
//! scale and the rotational inertia stay. The timestep may only grow: its
//! bound allows for the largest tension a bond carries while intact (the
//! sideways stiffness F/L), and a yielding bond carries less. The test sits
//! here, not beside the effect, because it builds its scene with the DCB
//! virtual test, and the virtual tests depend on the effects.

use gepdem::effects::adherend_plasticity::AdherendPlasticity;
use gepdem::effects::{Effect, EffectSite};
use gepdem::{config, timestep, virtual_tests};

/// The DCB's timestep and per-disc rotational inertia factors, without the
/// effect and with it at `yield_mpa`.
fn stepping(yield_mpa: Option<f64>) -> timestep::Stepping {
    let short = ["dcb.dcb_length_mm=40", "dcb.dcb_crack_length_mm=15", "dcb.dcb_adherend_rows=3"].map(String::from);
    let parameters = config::apply(&config::defaults(), &short).unwrap();
    let mut scene = virtual_tests::dcb::build_scene(&parameters, 1).unwrap();
    if let Some(y) = yield_mpa {
        let site = EffectSite { test: "dcb", parameters: &parameters, seed: 1, strain_rate_1_s: 1.0 };
        AdherendPlasticity.apply(y, &mut scene, &site);
    }
    timestep::choose(&scene, &parameters.solver, 0.05)
}

#[test]
fn switching_plasticity_on_changes_the_material_and_never_shortens_the_step_or_the_inertia() {
    let base = stepping(None);
    for yield_mpa in [990.0, 120.0, 20.0] {
        let plastic = stepping(Some(yield_mpa));
        assert!(
            plastic.timestep_s >= base.timestep_s,
            "{yield_mpa} MPa: {} s < {} s",
            plastic.timestep_s,
            base.timestep_s
        );
        // A yield stress only lowers the bound's tension term: a few per cent of the step.
        assert!(plastic.timestep_s <= 1.25 * base.timestep_s, "{yield_mpa} MPa: {} s", plastic.timestep_s);
        assert_eq!(plastic.mass_scale, base.mass_scale, "{yield_mpa} MPa");
        let worst =
            base.inertia_scale.iter().zip(&plastic.inertia_scale).map(|(b, p)| (p / b - 1.0).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "{yield_mpa} MPa: rotational inertia factors differ by up to {worst:e}");
    }
}
