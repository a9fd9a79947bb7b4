//! Uniaxial tension of the bulk adhesive (paper §3.1, Fig. 5): a 20 mm × 5 mm
//! bonded packing, the outer particle layers at each end gripped and pulled
//! apart at constant speed, strain read by an extensometer over the centre.

use std::collections::BTreeMap;

use native_dem::dim;

use super::interface::{
    Curve, PlotSeries, PlotSpec, Progress, QuasiStatic, TestContext, TestError, TestOutcome, VirtualTest,
};
use crate::config::Parameters;
use crate::engine::{Control, Engine, GroupMotion, InitialStretch, Observer, Protocol, Sample, SpeedUp};
use crate::scene::Scene;
use crate::specimen;
use crate::timestep::{self, Stepping};

pub struct UniaxialTension;

pub fn create() -> Box<dyn VirtualTest> {
    Box::new(UniaxialTension)
}

pub const GRIP_LEFT: &str = "grip_left";
pub const GRIP_RIGHT: &str = "grip_right";
pub const GAUGE_LEFT: &str = "gauge_left";
pub const GAUGE_RIGHT: &str = "gauge_right";
pub const EDGE_TOP: &str = "edge_top";
pub const EDGE_BOTTOM: &str = "edge_bottom";

/// The UT specimen with its grips, extensometer points and edge markers.
pub fn build_scene(parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
    let ut = &parameters.ut;
    let m = &parameters.material;
    let (length, width) = (ut.length_mm * 1e-3, ut.width_mm * 1e-3);
    let mut scene = specimen::bonded_block(m, &parameters.packing, length, width, seed);
    if scene.particles.is_empty() || scene.bonds.is_empty() {
        return Err(TestError::Setup("the UT packing produced no bonded particles".into()));
    }
    let dmax = 2.0 * m.rmin_mm * 1e-3 * m.alpha_a;
    let rmean = scene.mean_radius_m();
    let (xmin, xmax) = extent(&scene, 0);
    let (ymin, ymax) = extent(&scene, 1);
    let grip = ut.grip_layers as f64 * dmax;
    let centre = 0.5 * (xmin + xmax);
    let gauge = 0.5 * ut.gauge_length_mm * 1e-3;
    let groups = [
        (GRIP_LEFT, specimen::select(&scene, |p| p.position_m[0] < xmin + grip)),
        (GRIP_RIGHT, specimen::select(&scene, |p| p.position_m[0] > xmax - grip)),
        (GAUGE_LEFT, specimen::select(&scene, |p| (p.position_m[0] - (centre - gauge)).abs() < rmean)),
        (GAUGE_RIGHT, specimen::select(&scene, |p| (p.position_m[0] - (centre + gauge)).abs() < rmean)),
        (
            EDGE_TOP,
            specimen::select(&scene, |p| p.position_m[1] > ymax - dmax && (p.position_m[0] - centre).abs() < gauge),
        ),
        (
            EDGE_BOTTOM,
            specimen::select(&scene, |p| p.position_m[1] < ymin + dmax && (p.position_m[0] - centre).abs() < gauge),
        ),
    ];
    for (name, members) in groups {
        if members.is_empty() {
            return Err(TestError::Setup(format!("UT group `{name}` is empty: the specimen is too coarse")));
        }
        scene.groups.insert(name.to_string(), members);
    }
    Ok(scene)
}

fn mean_position(scene: &Scene, group: &str) -> [f64; 2] {
    let members = scene.group(group);
    let n = members.len().max(1) as f64;
    let sum = members.iter().fold([0.0, 0.0], |acc, &i| {
        let p = scene.particles[i as usize].position_m;
        [acc[0] + p[0], acc[1] + p[1]]
    });
    [sum[0] / n, sum[1] / n]
}

fn extent(scene: &Scene, axis: usize) -> (f64, f64) {
    scene.particles.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p.position_m[axis] - p.radius_m), hi.max(p.position_m[axis] + p.radius_m))
    })
}

pub fn protocol(parameters: &Parameters, scene: &Scene, stepping: &Stepping, frames: Option<u32>) -> Protocol {
    let ut = &parameters.ut;
    let length = ut.length_mm * 1e-3;
    let speed = ut.grip_speed_m_s;
    let strain_rate = speed / length;
    let steps_per_strain = 1.0 / (strain_rate * stepping.timestep_s);
    let factor = ut.speed_up_to_mach / timestep::loading_mach(scene, &parameters.solver, stepping, speed);
    let speed_up = (factor > 1.0).then(|| SpeedUp {
        from_step: (ut.speed_up_from_strain * steps_per_strain).round() as u64,
        to_step: (ut.speed_up_to_strain * steps_per_strain).round() as u64,
        factor,
    });
    let steps_for =
        |strain: f64| speed_up.map_or(strain * steps_per_strain, |s| s.steps_for(strain * steps_per_strain) as f64);
    // The grips' strain exceeds the gauge's once the specimen necks; allow headroom.
    let max_steps = steps_for(1.5 * ut.max_strain).ceil() as u64;
    let left_end = mean_position(scene, GRIP_LEFT)[0];
    let right_end = mean_position(scene, GRIP_RIGHT)[0];
    Protocol {
        motions: vec![
            GroupMotion { group: GRIP_LEFT.into(), velocity_m_s: [-0.5 * speed, 0.0] },
            GroupMotion { group: GRIP_RIGHT.into(), velocity_m_s: [0.5 * speed, 0.0] },
        ],
        speed_up,
        initial_stretch: Some(InitialStretch {
            origin_m: [0.5 * (left_end + right_end), 0.0],
            rate_1_s: [speed / (right_end - left_end), 0.0],
        }),
        probes: [GRIP_LEFT, GRIP_RIGHT, GAUGE_LEFT, GAUGE_RIGHT, EDGE_TOP, EDGE_BOTTOM].map(String::from).to_vec(),
        sample_every_steps: ((ut.sample_strain * steps_per_strain).round() as u64).max(1),
        frame_every_steps: frames.map(|n| ((steps_for(ut.max_strain) / n.max(1) as f64).round() as u64).max(1)),
        max_steps,
        ..Protocol::with_stepping("ut", &parameters.solver, scene, stepping)
    }
}

const QUASI_STATIC_FROM_STRAIN: f64 = 0.05;

pub const CURVE_HEADERS: [&str; 11] = [
    "time_s",
    "grip_displacement_mm",
    "eng_strain",
    "eng_stress_mpa",
    "true_strain",
    "true_stress_mpa",
    "lateral_strain",
    "kinetic_energy_j",
    "strain_energy_j",
    "bonds_softening",
    "bonds_broken",
];

/// Turns engine samples into the stress–strain curve and decides when the specimen has failed.
struct Extensometer {
    area_m2: f64,
    /// Gauge length, width and grip distance of the undeformed specimen (m).
    initial: (f64, f64, f64),
    stop_fraction: f64,
    max_strain: f64,
    rows: Vec<Vec<f64>>,
    peak_stress: f64,
    peak_strain: f64,
    /// The latest sample's progress, for the relay to pass on.
    progress: Option<(f64, String)>,
}

impl Observer for Extensometer {
    fn sample(&mut self, s: &Sample) -> Control {
        let [left, right, gauge_l, gauge_r, top, bottom] =
            [0, 1, 2, 3, 4, 5].map(|k| (s.probe_force_n[k], s.probe_position_m[k]));
        let (l0, w0, x0) = self.initial;
        let tension_n = 0.5 * (left.0[0] - right.0[0]);
        let stress_mpa = tension_n / self.area_m2 * 1e-6;
        let strain = (gauge_r.1[0] - gauge_l.1[0]) / l0 - 1.0;
        let width_ratio = (top.1[1] - bottom.1[1]) / w0;
        let grip_mm = (right.1[0] - left.1[0] - x0) * 1e3;
        if stress_mpa > self.peak_stress {
            self.peak_stress = stress_mpa;
            self.peak_strain = strain;
        }
        self.rows.push(vec![
            s.time_s,
            grip_mm,
            strain,
            stress_mpa,
            (1.0 + strain).max(f64::MIN_POSITIVE).ln(),
            stress_mpa / width_ratio,
            width_ratio - 1.0,
            s.kinetic_energy_j,
            s.strain_energy_j,
            s.bonds.softening as f64,
            (s.bonds.broken_tension + s.bonds.broken_shear) as f64,
        ]);
        self.progress = Some((
            strain.max(grip_mm * 1e-3 / x0) / self.max_strain,
            format!("strain {strain:.3}, stress {stress_mpa:.3} MPa, peak {:.3} MPa", self.peak_stress),
        ));
        // Not tied to the gauge strain: a tear outside the gauge makes it recover.
        let failed = self.peak_stress > 0.0 && stress_mpa < self.stop_fraction * self.peak_stress;
        let grip_strain = grip_mm * 1e-3 / x0;
        if failed || strain >= self.max_strain || grip_strain >= 1.5 * self.max_strain {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

/// Forwards samples to the extensometer and frames/progress to the caller.
struct Relay<'a, 'b> {
    inner: Extensometer,
    ctx: &'a mut TestContext<'b>,
}

impl Observer for Relay<'_, '_> {
    fn sample(&mut self, s: &Sample) -> Control {
        let c = self.inner.sample(s);
        if let Some((fraction, message)) = self.inner.progress.take() {
            (self.ctx.on_progress)(Progress { fraction: fraction.clamp(0.0, 1.0), message });
        }
        c
    }
    fn frame(&mut self, frame: &crate::engine::Frame) -> anyhow::Result<()> {
        (self.ctx.on_frame)(frame)
    }
}

impl VirtualTest for UniaxialTension {
    fn name(&self) -> &'static str {
        "ut"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &[
            "tensile_strength_mpa",
            "peak_strain",
            "secant_modulus_mpa",
            "initial_modulus_mpa",
            "poisson_ratio",
            "energy_to_failure_mj_m3",
            "grip_strain_at_failure",
            "failure_in_gauge",
        ]
    }

    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
        build_scene(parameters, seed)
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        let parameters = ctx.parameters.clone();
        let mut scene = build_scene(&parameters, ctx.seed)?;
        ctx.apply_effects(&mut scene, "ut", crate::effects::strain_rate::ut_strain_rate(&parameters));
        let stepping = timestep::choose(&scene, &parameters.solver, parameters.ut.grip_speed_m_s);
        let protocol = protocol(&parameters, &scene, &stepping, ctx.frames);
        let observer = Extensometer {
            area_m2: parameters.ut.width_mm * 1e-3 * dim::THICKNESS_M,
            initial: (
                mean_position(&scene, GAUGE_RIGHT)[0] - mean_position(&scene, GAUGE_LEFT)[0],
                mean_position(&scene, EDGE_TOP)[1] - mean_position(&scene, EDGE_BOTTOM)[1],
                mean_position(&scene, GRIP_RIGHT)[0] - mean_position(&scene, GRIP_LEFT)[0],
            ),
            stop_fraction: parameters.ut.stop_fraction_of_peak,
            max_strain: parameters.ut.max_strain,
            rows: Vec::new(),
            peak_stress: 0.0,
            peak_strain: 0.0,
            progress: None,
        };
        let mut relay = Relay { inner: observer, ctx };
        let run = engine.run(&scene, &protocol, &mut relay)?;
        let ext = relay.inner;
        let curve = Curve { headers: CURVE_HEADERS.map(String::from).to_vec(), rows: ext.rows };
        let strain = curve.column("eng_strain").unwrap_or_default();
        let stress = curve.column("eng_stress_mpa").unwrap_or_default();
        let bulk = crate::reduction::bulk::bulk(&strain, &stress);
        let mut props = BTreeMap::new();
        props.insert("tensile_strength_mpa".to_string(), bulk.map(|b| b.tensile_strength_mpa));
        props.insert("peak_strain".to_string(), bulk.map(|b| b.peak_strain));
        props.insert("secant_modulus_mpa".to_string(), bulk.and_then(|b| b.secant_modulus_mpa));
        props.insert("initial_modulus_mpa".to_string(), bulk.and_then(|b| b.initial_modulus_mpa));
        props.insert("energy_to_failure_mj_m3".to_string(), bulk.map(|b| b.energy_to_failure_mj_m3));
        let lateral = curve.column("lateral_strain").unwrap_or_default();
        let pre_peak = bulk.map_or(0, |b| strain.iter().position(|&e| e == b.peak_strain).map_or(0, |k| k + 1));
        let poisson = crate::reduction::interpolate_first_crossing(
            &strain[..pre_peak],
            &lateral[..pre_peak],
            crate::reduction::bulk::SECANT_STRAIN,
        )
        .map(|l| -l / crate::reduction::bulk::SECANT_STRAIN);
        props.insert("poisson_ratio".to_string(), poisson);
        // A tear outside the gauge unloads it: its strain falls back below ε_p
        // and ε_p itself is then unreliable (paper §3.2).
        let final_strain = strain.last().copied();
        props.insert(
            "failure_in_gauge".to_string(),
            bulk.zip(final_strain).map(|(b, e)| if e >= b.peak_strain { 1.0 } else { 0.0 }),
        );
        // Where the specimen tore, seen by the grips (the gauge unloads when the
        // tear lies outside it); `None` if it never fell below the stop fraction.
        let grip_distance_m = ext.initial.2;
        let grip = curve.column("grip_displacement_mm").unwrap_or_default();
        let torn = bulk
            .zip(stress.last())
            .is_some_and(|(b, &last)| last < parameters.ut.stop_fraction_of_peak * b.tensile_strength_mpa);
        props.insert(
            "grip_strain_at_failure".to_string(),
            grip.last().filter(|_| torn).map(|mm| mm * 1e-3 / grip_distance_m),
        );
        // Near ε = 0 the strain energy is still ~0 and the ratio says nothing;
        // "pre-peak" is by time, since a tear outside the gauge unloads it.
        let kinetic = curve.column("kinetic_energy_j").unwrap_or_default();
        let stored = curve.column("strain_energy_j").unwrap_or_default();
        let energy_ratios: Vec<f64> = (0..strain.len())
            .map(|k| if strain[k] > QUASI_STATIC_FROM_STRAIN && stored[k] > 0.0 { kinetic[k] / stored[k] } else { 0.0 })
            .collect();
        Ok(TestOutcome {
            test: "ut",
            labels: BTreeMap::new(),
            properties: props,
            curve,
            quasi_static: QuasiStatic {
                max_kinetic_to_strain_energy_pre_peak: energy_ratios.iter().take(pre_peak).cloned().fold(0.0, f64::max),
                mean_kinetic_to_strain_energy: energy_ratios.iter().sum::<f64>() / energy_ratios.len().max(1) as f64,
                mass_scale: stepping.mass_scale,
                loading_mach: timestep::measured_mach(&scene, &stepping, parameters.ut.grip_speed_m_s),
            },
            stepping,
            particles: scene.particles.len(),
            bonds: scene.bonds.len(),
            run,
            plot: PlotSpec {
                title: format!("Uniaxial tension, {} particles", scene.particles.len()),
                file: "stress_strain.svg".into(),
                x_label: "strain (-)".into(),
                y_label: "stress (MPa)".into(),
                series: vec![
                    PlotSeries { label: "engineering".into(), x: "eng_strain".into(), y: "eng_stress_mpa".into() },
                    PlotSeries {
                        label: "true: ln(1+ε), F/(w·t)".into(),
                        x: "true_strain".into(),
                        y: "true_stress_mpa".into(),
                    },
                ],
            },
        })
    }
}
