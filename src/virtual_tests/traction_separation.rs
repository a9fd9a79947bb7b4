//! The interlaminar models of the paper's Fig. 10: the adhesive layer of a
//! joint between two rigid adherend rows, opened (normal, mode I) or slid
//! (shear, mode II) at the joint loading speed. The traction–separation curve
//! gives the fracture energy as the area under it until the traction falls to
//! `joint.fracture_threshold` of the peak (§4.2). `normal.rs` and `shear.rs`
//! register the two directions.

use std::collections::BTreeMap;

use native_dem::dim;

use super::interface::{Curve, PlotSeries, PlotSpec, Progress, QuasiStatic, TestContext, TestError, TestOutcome};
use crate::config::Parameters;
use crate::engine::{Control, Engine, Frame, GroupMotion, InitialStretch, Observer, Protocol, Sample};
use crate::reduction::traction_separation::TractionSeparation;
use crate::scene::Scene;
use crate::specimen::joint::{self, ADHEREND_BOTTOM, ADHEREND_TOP};
use crate::timestep;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Opening across the layer (y): mode I.
    Normal,
    /// Sliding along the layer (x): mode II.
    Shear,
}

impl Direction {
    fn axis(self) -> usize {
        match self {
            Direction::Normal => 1,
            Direction::Shear => 0,
        }
    }

    pub fn test_name(self) -> &'static str {
        match self {
            Direction::Normal => "normal",
            Direction::Shear => "shear",
        }
    }
}

pub const PROPERTY_NAMES: [&str; 5] = [
    "fracture_energy_n_per_mm",
    "peak_traction_mpa",
    "separation_at_peak_mm",
    "separation_at_failure_mm",
    "plateau_fraction",
];

pub const CURVE_HEADERS: [&str; 8] = [
    "time_s",
    "separation_mm",
    "traction_mpa",
    "cross_traction_mpa",
    "kinetic_energy_j",
    "strain_energy_j",
    "bonds_softening",
    "bonds_broken",
];

pub fn build_scene(parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
    joint::layer_between_rigid_adherends(parameters, seed).map_err(|e| TestError::Setup(e.to_string()))
}

fn protocol(
    parameters: &Parameters,
    scene: &Scene,
    stepping: &timestep::Stepping,
    direction: Direction,
    frames: Option<u32>,
) -> Protocol {
    let j = &parameters.joint;
    let speed = j.load_speed_m_s;
    let steps_per_mm = 1e-3 / (speed * stepping.timestep_s);
    let mut velocity = [0.0, 0.0];
    velocity[direction.axis()] = speed;
    let thickness = j.adhesive_thickness_mm * 1e-3;
    Protocol {
        motions: vec![
            GroupMotion { group: ADHEREND_BOTTOM.into(), velocity_m_s: [0.0, 0.0] },
            GroupMotion { group: ADHEREND_TOP.into(), velocity_m_s: velocity },
        ],
        // Opening starts on the uniform stretching field; sliding has no diagonal field to start on.
        initial_stretch: (direction == Direction::Normal)
            .then(|| InitialStretch { origin_m: [0.0, 0.0], rate_1_s: [0.0, speed / thickness] }),
        probes: vec![ADHEREND_BOTTOM.into(), ADHEREND_TOP.into()],
        sample_every_steps: ((j.sample_separation_mm * steps_per_mm).round() as u64).max(1),
        frame_every_steps: frames
            .map(|n| ((j.max_separation_mm * steps_per_mm / n.max(1) as f64).round() as u64).max(1)),
        max_steps: (j.max_separation_mm * steps_per_mm).ceil() as u64,
        ..Protocol::with_stepping(direction.test_name(), &parameters.solver, scene, stepping)
    }
}

/// What the joint gauges share: the peak of the measured quantity so far, the
/// progress report, and the stop rule (fallen below `stop_fraction` of the
/// peak, or at the largest opening).
pub(super) struct PeakWatch {
    pub max_opening_mm: f64,
    pub stop_fraction: f64,
    pub peak: f64,
}

impl PeakWatch {
    pub fn new(max_opening_mm: f64, stop_fraction: f64) -> Self {
        PeakWatch { max_opening_mm, stop_fraction, peak: 0.0 }
    }

    /// Takes `value` at `opening_mm` (into the peak only once `counts`), reports
    /// progress and says whether to go on.
    pub fn update(
        &mut self,
        opening_mm: f64,
        value: f64,
        counts: bool,
        ctx: &mut TestContext,
        message: impl FnOnce(f64) -> String,
    ) -> Control {
        if counts {
            self.peak = self.peak.max(value);
        }
        (ctx.on_progress)(Progress {
            fraction: (opening_mm / self.max_opening_mm).clamp(0.0, 1.0),
            message: message(self.peak),
        });
        let failed = counts && self.peak > 0.0 && value < self.stop_fraction * self.peak;
        if failed || opening_mm >= self.max_opening_mm {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

/// Turns samples into traction and separation, and stops once the traction
/// has fallen below the threshold after its peak.
struct Gauge<'a, 'b> {
    axis: usize,
    area_m2: f64,
    start: Option<([f64; 2], [f64; 2])>,
    watch: PeakWatch,
    rows: Vec<Vec<f64>>,
    ctx: &'a mut TestContext<'b>,
}

impl Observer for Gauge<'_, '_> {
    fn sample(&mut self, s: &Sample) -> Control {
        let (bottom, top) = (s.probe_position_m[0], s.probe_position_m[1]);
        let (b0, t0) = *self.start.get_or_insert((bottom, top));
        let separation_mm = ((top[self.axis] - t0[self.axis]) - (bottom[self.axis] - b0[self.axis])) * 1e3;
        // The interactions hold the top adherend back: traction is minus their force on it.
        let force = s.probe_force_n[1];
        let traction = -force[self.axis] / self.area_m2 * 1e-6;
        let cross = -force[1 - self.axis] / self.area_m2 * 1e-6;
        self.rows.push(vec![
            s.time_s,
            separation_mm,
            traction,
            cross,
            s.kinetic_energy_j,
            s.strain_energy_j,
            s.bonds.softening as f64,
            (s.bonds.broken_tension + s.bonds.broken_shear) as f64,
        ]);
        self.watch.update(separation_mm, traction, true, self.ctx, |peak| {
            format!("separation {separation_mm:.3} mm, traction {traction:.3} MPa, peak {peak:.3} MPa")
        })
    }

    fn frame(&mut self, frame: &Frame) -> anyhow::Result<()> {
        (self.ctx.on_frame)(frame)
    }
}

/// Runs one direction and returns the outcome with the traction–separation reading.
pub fn run(
    direction: Direction,
    engine: &mut dyn Engine,
    ctx: &mut TestContext,
) -> Result<(TestOutcome, Option<TractionSeparation>), TestError> {
    let mut scene = build_scene(ctx.parameters, ctx.seed)?;
    ctx.apply_effects(&mut scene, direction.test_name(), super::interface::joint_strain_rate(ctx.parameters));
    run_scene(direction, engine, ctx, scene)
}

/// The same on another layer of `joint.bond_length_mm` between the rigid
/// groups [`ADHEREND_BOTTOM`] and [`ADHEREND_TOP`] (e.g. a joint's own
/// adherend surfaces).
pub fn run_scene(
    direction: Direction,
    engine: &mut dyn Engine,
    ctx: &mut TestContext,
    scene: Scene,
) -> Result<(TestOutcome, Option<TractionSeparation>), TestError> {
    let parameters = ctx.parameters.clone();
    let j = &parameters.joint;
    let stepping = timestep::choose(&scene, &parameters.solver, j.load_speed_m_s);
    let protocol = protocol(&parameters, &scene, &stepping, direction, ctx.frames);
    let mut gauge = Gauge {
        axis: direction.axis(),
        area_m2: j.bond_length_mm * 1e-3 * dim::THICKNESS_M,
        start: None,
        watch: PeakWatch::new(j.max_separation_mm, j.fracture_threshold),
        rows: Vec::new(),
        ctx,
    };
    let run = engine.run(&scene, &protocol, &mut gauge)?;
    let curve = Curve { headers: CURVE_HEADERS.map(String::from).to_vec(), rows: gauge.rows };
    let separation = curve.column("separation_mm").unwrap_or_default();
    let traction = curve.column("traction_mpa").unwrap_or_default();
    let reading =
        crate::reduction::traction_separation::traction_separation(&separation, &traction, j.fracture_threshold);
    let mut props = BTreeMap::new();
    let values = reading.map(|r| {
        [
            r.fracture_energy_n_per_mm,
            r.peak_traction_mpa,
            r.separation_at_peak_mm,
            r.separation_at_failure_mm,
            r.plateau_fraction,
        ]
    });
    for (k, name) in PROPERTY_NAMES.iter().enumerate() {
        props.insert(name.to_string(), values.map(|v| v[k]));
    }
    let peak_row = traction.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(k, _)| k);
    let (title, x_label) = match direction {
        Direction::Normal => ("Normal (mode I) interlaminar model", "opening (mm)"),
        Direction::Shear => ("Shear (mode II) interlaminar model", "slip (mm)"),
    };
    let mach = timestep::measured_mach(&scene, &stepping, j.load_speed_m_s);
    let quasi_static = QuasiStatic::before_peak(&curve, peak_row, stepping.mass_scale, mach);
    let outcome = TestOutcome {
        test: direction.test_name(),
        labels: BTreeMap::new(),
        properties: props,
        curve,
        quasi_static,
        stepping,
        particles: scene.particles.len(),
        bonds: scene.bonds.len(),
        run,
        plot: PlotSpec {
            title: format!("{title}, {} mm adhesive, {} particles", j.adhesive_thickness_mm, scene.particles.len()),
            file: "traction_separation.svg".into(),
            x_label: x_label.into(),
            y_label: "traction (MPa)".into(),
            series: vec![PlotSeries { label: String::new(), x: "separation_mm".into(), y: "traction_mpa".into() }],
        },
    };
    Ok((outcome, reading))
}
