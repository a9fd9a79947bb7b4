//! Draws the soft-bond force–separation law under pure tension, for both
//! readings of `sb_cut`, by driving one bond of the Table 4 adhesive through
//! `SoftBond::update` (the same code every engine calls), with one
//! unload–reload cycle on the softening branch.
//!
//!     cargo run --release --example soft_bond_law -- docs/soft_bond_law.svg

use native_dem::laws::{BondHistory, BondResponse, BreakRule, SoftBond};

use gepdem::config;
use gepdem::output::plot;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "docs/soft_bond_law.svg".into());
    let material = config::defaults().material;
    let r = material.rmin_mm * 1e-3;
    let mut series = Vec::new();
    for (rule, label) in
        [(BreakRule::Gamma, "(a) breaks at γ·σ_t"), (BreakRule::OneMinusGamma, "(b) breaks at (1−γ)·σ_t")]
    {
        let mut params = material.soft_bond();
        params.break_rule = rule;
        let bond = SoftBond::new(&params, r, r, 2.0 * r);
        let ut = bond.onset_stretch;
        // Load to 4·u_t, unload to 2·u_t, reload, then pull to breakage.
        let mut path_u: Vec<f64> = (0..=400).map(|k| 4.0 * ut * k as f64 / 400.0).collect();
        path_u.extend((0..=100).map(|k| 4.0 * ut - 2.0 * ut * k as f64 / 100.0));
        path_u.extend((0..=2000).map(|k| 2.0 * ut + 100.0 * ut * k as f64 / 2000.0));
        let mut history = BondHistory::default();
        let mut response = BondResponse::default();
        let mut points = Vec::new();
        for u in path_u {
            if history.state.is_broken() {
                break;
            }
            bond.update(&mut history, bond.rest_length_m + u, 0.0, 0.0, 0.0, &mut response);
            points.push((u / ut, response.normal_force / (bond.tensile_strength * bond.area)));
        }
        series.push(plot::Series { label: label.into(), points });
    }
    plot::line_plot_svg(
        std::path::Path::new(&path),
        &plot::LinePlot {
            title: "Soft bond in tension (Table 4, ζ = 100, γ = 0.9)",
            x_label: "normal stretch / u_t (-)",
            y_label: "normal force / (σ_t·A) (-)",
            series,
        },
    )?;
    println!("wrote {path}");
    Ok(())
}
