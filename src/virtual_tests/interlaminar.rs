//! `--test interlaminar`: both interlaminar models on the same packing seed,
//! normal then shear, so that one campaign sample yields G_IC and G_IIC
//! together (the interlaminar campaign of paper §4.2).

use std::collections::BTreeMap;

use super::interface::{Curve, PlotSeries, PlotSpec, TestContext, TestError, TestOutcome, VirtualTest};
use super::traction_separation::{self, Direction};
use crate::config::Parameters;
use crate::engine::Engine;
use crate::scene::Scene;

pub struct Interlaminar;

pub fn create() -> Box<dyn VirtualTest> {
    Box::new(Interlaminar)
}

const PROPERTIES: [&str; 6] = [
    "mode_i_fracture_energy_n_per_mm",
    "mode_ii_fracture_energy_n_per_mm",
    "normal_peak_traction_mpa",
    "shear_peak_traction_mpa",
    "normal_plateau_fraction",
    "shear_plateau_fraction",
];

impl VirtualTest for Interlaminar {
    fn name(&self) -> &'static str {
        "interlaminar"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &PROPERTIES
    }

    /// The normal and the shear model, one after the other.
    fn relative_cost(&self) -> f64 {
        1.4
    }

    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
        traction_separation::build_scene(parameters, seed)
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        let (normal, n) = traction_separation::run(Direction::Normal, engine, ctx)?;
        let (shear, s) = traction_separation::run(Direction::Shear, engine, ctx)?;
        let values = [
            n.map(|r| r.fracture_energy_n_per_mm),
            s.map(|r| r.fracture_energy_n_per_mm),
            n.map(|r| r.peak_traction_mpa),
            s.map(|r| r.peak_traction_mpa),
            n.map(|r| r.plateau_fraction),
            s.map(|r| r.plateau_fraction),
        ];
        let properties: BTreeMap<String, Option<f64>> = PROPERTIES.iter().map(|p| p.to_string()).zip(values).collect();
        // Side by side, the shorter run padded with NaN (CSV `NaN`, skipped by plots).
        let columns = ["separation_mm", "traction_mpa"];
        let mut headers = Vec::new();
        let mut data = Vec::new();
        for (mode, c) in [("normal", &normal.curve), ("shear", &shear.curve)] {
            for col in columns {
                headers.push(format!("{mode}_{col}"));
                data.push(c.column(col).unwrap_or_default());
            }
        }
        let length = data.iter().map(Vec::len).max().unwrap_or(0);
        let rows = (0..length).map(|k| data.iter().map(|c| c.get(k).copied().unwrap_or(f64::NAN)).collect()).collect();
        let mut run = normal.run.clone();
        run.steps += shear.run.steps;
        run.simulated_time_s += shear.run.simulated_time_s;
        run.time_by_stage = match (normal.run.time_by_stage, shear.run.time_by_stage) {
            (Some(a), Some(b)) => Some(a.plus(b)),
            (a, b) => a.or(b),
        };
        Ok(TestOutcome {
            test: "interlaminar",
            labels: BTreeMap::new(),
            properties,
            curve: Curve { headers, rows },
            quasi_static: if shear.quasi_static.max_kinetic_to_strain_energy_pre_peak
                > normal.quasi_static.max_kinetic_to_strain_energy_pre_peak
            {
                shear.quasi_static
            } else {
                normal.quasi_static
            },
            stepping: normal.stepping,
            particles: normal.particles,
            bonds: normal.bonds,
            run,
            plot: PlotSpec {
                title: "Interlaminar models: normal (mode I) and shear (mode II)".into(),
                file: "traction_separation.svg".into(),
                x_label: "separation (mm)".into(),
                y_label: "traction (MPa)".into(),
                series: ["normal", "shear"]
                    .map(|m| PlotSeries {
                        label: m.into(),
                        x: format!("{m}_separation_mm"),
                        y: format!("{m}_traction_mpa"),
                    })
                    .to_vec(),
            },
        })
    }
}
