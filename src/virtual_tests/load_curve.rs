//! The load–displacement record the joint tests (DCB, ENF, SLJ) share: one
//! row per sample with the same columns, the peak so far, the progress line
//! and the stop rule. Each test only says how a sample becomes its
//! displacement and load.

use super::interface::{Curve, TestContext};
use super::traction_separation::PeakWatch;
use crate::engine::{Control, Sample};

pub(super) struct LoadCurve {
    /// What the abscissa is called in the progress line and its column (`opening`, …).
    what: &'static str,
    width_mm: f64,
    pub watch: PeakWatch,
    rows: Vec<Vec<f64>>,
}

impl LoadCurve {
    pub fn new(what: &'static str, max_mm: f64, stop_fraction: f64, width_mm: f64) -> Self {
        LoadCurve { what, width_mm, watch: PeakWatch::new(max_mm, stop_fraction), rows: Vec::new() }
    }

    /// Records `load` (N/mm of width) at `displacement_mm`; it counts for the
    /// peak and the stop rule only once `counts` (past the start-up).
    pub fn record(
        &mut self,
        s: &Sample,
        displacement_mm: f64,
        load: f64,
        counts: bool,
        ctx: &mut TestContext,
    ) -> Control {
        self.rows.push(vec![
            s.time_s,
            displacement_mm,
            load,
            load * self.width_mm,
            s.kinetic_energy_j,
            s.strain_energy_j,
            (s.bonds.broken_tension + s.bonds.broken_shear) as f64,
        ]);
        let what = self.what;
        self.watch.update(displacement_mm, load, counts, ctx, |peak| {
            format!("{what} {displacement_mm:.3} mm, load {load:.3} N/mm, peak {peak:.3} N/mm")
        })
    }

    pub fn into_curve(self) -> Curve {
        let headers = [
            "time_s".to_string(),
            format!("{}_mm", self.what),
            "load_n_per_mm".into(),
            "load_n".into(),
            "kinetic_energy_j".into(),
            "strain_energy_j".into(),
            "bonds_broken".into(),
        ];
        Curve { headers: headers.to_vec(), rows: self.rows }
    }
}
