//! `--test dcb`: the double cantilever beam (mode I, paper §4.3, Fig. 13(a)).
//! Two aluminium arms (hexagonal lattices from E and ν) bonded by the adhesive
//! beyond an initial crack a₀; the mid-row disc at the end of each arm is the
//! load pin, and the pins open at `joint.load_speed_m_s`. G_IC comes from the
//! load–opening curve by the compliance-based beam method (CBBM), next to the
//! interlaminar normal model's value for the same parameters.
//!
//! Before the DCB, its layer runs as the interlaminar normal model, whose
//! rigid rows are discs of the layer's r_min like the skin the arms carry,
//! so its interface is the DCB's. The initial slope is the layer's stiffness
//! per area k_layer, so each arm rests on a foundation of 2·k_layer
//! (Kanninen's beam on an elastic foundation gives the initial compliance to
//! compare with), and its G, through beam theory, the opening at which the
//! crack should start. The density scale keeps the loading to the
//! estimated initiation opening `LOAD_PERIODS` bending periods of the arms
//! long, whatever the requested opening; the specimen starts on the velocity
//! field of its static deflection, so the pins can start at full speed.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::interface::{Curve, PlotSeries, PlotSpec, QuasiStatic, TestContext, TestError, TestOutcome, VirtualTest};
use super::load_curve::LoadCurve;
use super::traction_separation::{self, Direction};
use crate::adherend;
use crate::config::{self, Parameters, SectionConfig};
use crate::engine::{Control, Engine, Frame, GroupMotion, Observer, Protocol, Sample};
use crate::joint_theory::DcbOnFoundation;
use crate::scene::Scene;
use crate::specimen::joint::{self, AdherendSpec, JointGeometry, ADHEREND_BOTTOM, ADHEREND_TOP, ADHESIVE};
use crate::timestep;

pub struct DoubleCantileverBeam;

pub fn create() -> Box<dyn VirtualTest> {
    Box::new(DoubleCantileverBeam)
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DcbConfig {
    pub dcb_length_mm: f64,
    pub dcb_adherend_thickness_mm: f64,
    pub dcb_crack_length_mm: f64,
    pub dcb_width_mm: f64,
    pub dcb_adherend_rows: u32,
    pub dcb_max_opening_mm: f64,
    pub dcb_stop_fraction_of_peak: f64,
    pub dcb_sample_opening_mm: f64,
}

impl config::SectionConfig for DcbConfig {
    const NAME: &'static str = "dcb";
    const RANK: u32 = 10;
    const DEFAULTS_TOML: &'static str = r#"
# Double cantilever beam (mode I). Geometry after ISO 25217 scaled to the
# paper's aluminium specimens (the paper gives no dimensions); loads are per
# unit width and also scaled to dcb_width_mm.
dcb_length_mm = 100.0            # specimen length
dcb_adherend_thickness_mm = 3.0  # each arm
dcb_crack_length_mm = 35.0       # initial crack a0, from the load line
dcb_width_mm = 25.0              # specimen width the loads are scaled to
dcb_adherend_rows = 6            # disc rows through each arm
dcb_max_opening_mm = 30.0        # stop at this load-line opening regardless (the crack starts near 20 mm)
dcb_stop_fraction_of_peak = 0.3  # stop once the load has fallen below this fraction of the peak
dcb_sample_opening_mm = 0.02     # opening increment between recorded curve points
"#;

    fn check(&self, rules: &config::Check) -> Result<(), config::ConfigError> {
        rules.positive("dcb.dcb_length_mm", self.dcb_length_mm)?;
        rules.positive("dcb.dcb_adherend_thickness_mm", self.dcb_adherend_thickness_mm)?;
        rules.rule(
            "dcb.dcb_crack_length_mm",
            self.dcb_crack_length_mm,
            self.dcb_crack_length_mm > 0.0 && self.dcb_crack_length_mm < self.dcb_length_mm,
            "must be > 0 and shorter than dcb.dcb_length_mm",
        )?;
        rules.positive("dcb.dcb_width_mm", self.dcb_width_mm)?;
        rules.rule(
            "dcb.dcb_adherend_rows",
            self.dcb_adherend_rows as f64,
            self.dcb_adherend_rows >= 3,
            "must be ≥ 3 (a beam needs rows to bend)",
        )?;
        rules.positive("dcb.dcb_max_opening_mm", self.dcb_max_opening_mm)?;
        rules.within("dcb.dcb_stop_fraction_of_peak", self.dcb_stop_fraction_of_peak, 0.0, 1.0, "must be in [0, 1]")?;
        rules.positive("dcb.dcb_sample_opening_mm", self.dcb_sample_opening_mm)?;
        Ok(())
    }
}

crate::register_test_section!(DcbConfig);

pub const PIN_TOP: &str = "pin_top";
pub const PIN_BOTTOM: &str = "pin_bottom";

/// The load must take this many periods of the arms' first bending mode to
/// reach the estimated initiation opening: slower than that, inertia no
/// longer shows in the load (quasi-static).
const LOAD_PERIODS: f64 = 20.0;
/// The elastic window must last at least this many bending periods, a guard
/// for layers whose estimated initiation comes late. The start-up transient
/// rings through a shorter window: for the default specimen (seed 1, run to
/// 1.3 mm) C₀ is +5.9, +1.8, −0.6 and −1.4 % off beam theory at 1.9, 2.5,
/// 3.1 and 3.8 periods (density scales 382, 215, 137.5 and 95.5; 52 272 to
/// 104 544 steps). 2.5 is the fewest periods within 2 %.
const WINDOW_PERIODS: f64 = 2.5;
/// The elastic window for the initial compliance: loads at which the crack-tip
/// traction of the beam-on-foundation estimate stays below this fraction of
/// the layer's peak traction (where its traction–separation is still linear).
const ELASTIC_TRACTION_FRACTION: f64 = 0.2;
/// The window opens at this fraction of its upper opening: the first moments
/// carry the transient of the pins starting at full speed.
const START_UP_FRACTION: f64 = 0.15;
/// Fraction of the peak load above which the CBBM R-curve counts as propagation (its plateau).
const PLATEAU_LOAD_FRACTION: f64 = 0.5;

const PROPERTIES: [&str; 12] = [
    "peak_load_n_per_mm",
    "peak_load_n",
    "opening_at_peak_mm",
    "initial_compliance_mm_per_n_per_mm",
    "beam_theory_compliance_mm_per_n_per_mm",
    "layer_stiffness_mpa_per_mm",
    "layer_fracture_energy_n_per_mm",
    "elastic_window_opening_mm",
    "estimated_initiation_opening_mm",
    "fracture_energy_n_per_mm",
    "fracture_energy_on_foundation_n_per_mm",
    "fracture_energy_traction_separation_n_per_mm",
];

fn geometry(p: &Parameters) -> (JointGeometry, f64) {
    let d = &DcbConfig::of(p);
    let (bottom, top) = p.joint.adherend_names();
    let h = d.dcb_adherend_thickness_mm * 1e-3;
    let length = d.dcb_length_mm * 1e-3;
    let r = joint::adherend_radius(h, d.dcb_adherend_rows as usize);
    let load_line = r;
    let g = JointGeometry {
        bottom: AdherendSpec { material: bottom.into(), x0_m: 0.0, length_m: length, thickness_m: h },
        top: AdherendSpec { material: top.into(), x0_m: 0.0, length_m: length, thickness_m: h },
        bond_from_m: load_line + d.dcb_crack_length_mm * 1e-3,
        bond_to_m: length,
        adherend_rows: d.dcb_adherend_rows as usize,
    };
    (g, load_line)
}

pub fn build_scene(p: &Parameters, seed: u64) -> Result<Scene, TestError> {
    let (g, load_line) = geometry(p);
    let mut scene = joint::bonded_joint(p, &g, seed).map_err(|e| TestError::Setup(e.to_string()))?;
    for (pin, arm) in [(PIN_TOP, ADHEREND_TOP), (PIN_BOTTOM, ADHEREND_BOTTOM)] {
        let members = scene.group(arm);
        let mid =
            members.iter().map(|&i| scene.particles[i as usize].position_m[1]).sum::<f64>() / members.len() as f64;
        let nearest = members
            .iter()
            .copied()
            .min_by(|&a, &b| {
                let d = |k: u32| {
                    let q = scene.particles[k as usize].position_m;
                    (q[0] - load_line).powi(2) + (q[1] - mid).powi(2)
                };
                d(a).total_cmp(&d(b))
            })
            .ok_or_else(|| TestError::Setup(format!("DCB arm `{arm}` has no particles")))?;
        scene.groups.insert(pin.into(), vec![nearest]);
    }
    Ok(scene)
}

/// The first bending period of an arm clamped at the crack tip,
/// T₁ = 2π a₀²√12 / (1.875²·c·h), c = √(E/ρ).
fn bending_period_s(p: &Parameters, arm: &adherend::AdherendMaterial) -> f64 {
    let d = &DcbConfig::of(p);
    let (a0, h) = (d.dcb_crack_length_mm * 1e-3, d.dcb_adherend_thickness_mm * 1e-3);
    let c = (arm.youngs_modulus_gpa * 1e9 / arm.density_kg_m3).sqrt();
    2.0 * std::f64::consts::PI * a0 * a0 * 12f64.sqrt() / (1.875f64.powi(2) * c * h)
}

/// Density scale that makes the time to the estimated initiation opening
/// `LOAD_PERIODS` bending periods, and the time through the elastic window at
/// least `WINDOW_PERIODS`. Neither depends on how far the run goes, so the
/// early, elastic part is equally quasi-static in a short and a long run.
fn density_scale(p: &Parameters, arm: &adherend::AdherendMaterial, initiation_m: f64, window_m: f64) -> f64 {
    let period = bending_period_s(p, arm);
    let speed = p.joint.load_speed_m_s;
    let to_initiation = (initiation_m / speed / LOAD_PERIODS / period).powi(2);
    let through_window = (window_m / speed / WINDOW_PERIODS / period).powi(2);
    to_initiation.min(through_window).max(1.0)
}

/// What the DCB takes from a traction–separation run of its layer.
struct Layer {
    /// Traction per opening between rigid adherends (Pa/m).
    stiffness_pa_per_m: f64,
    peak_traction_pa: f64,
    /// The model's G; if the layer has not failed within its largest
    /// separation, the energy to there (a lower bound).
    fracture_energy_j_m2: f64,
    reported_fracture_energy_n_per_mm: Option<f64>,
}

fn layer_from(
    curve: &Curve,
    reading: Option<crate::reduction::traction_separation::TractionSeparation>,
) -> Result<Layer, TestError> {
    let separation = curve.column("separation_mm").unwrap_or_default();
    let traction = curve.column("traction_mpa").unwrap_or_default();
    let slope = crate::reduction::traction_separation::initial_traction_slope(
        &separation,
        &traction,
        ELASTIC_TRACTION_FRACTION,
    )
    .filter(|k| *k > 0.0)
    .ok_or_else(|| {
        TestError::Setup("the normal interlaminar model gave no initial traction–separation slope".into())
    })?;
    let peak = traction.iter().cloned().fold(0.0, f64::max);
    let energy_to_end: f64 =
        separation.windows(2).zip(traction.windows(2)).map(|(s, t)| 0.5 * (t[0] + t[1]) * (s[1] - s[0])).sum();
    let g = reading.map_or(energy_to_end, |r| r.fracture_energy_n_per_mm);
    Ok(Layer {
        stiffness_pa_per_m: slope * 1e9,
        peak_traction_pa: peak * 1e6,
        fracture_energy_j_m2: g * 1e3,
        reported_fracture_energy_n_per_mm: reading.map(|r| r.fracture_energy_n_per_mm),
    })
}

struct LoadGauge<'a, 'b> {
    start: Option<([f64; 2], [f64; 2])>,
    /// Before this opening the load is start-up and does not count for the peak.
    start_up_mm: f64,
    record: LoadCurve,
    ctx: &'a mut TestContext<'b>,
}

impl Observer for LoadGauge<'_, '_> {
    fn sample(&mut self, s: &Sample) -> Control {
        let (bottom, top) = (s.probe_position_m[0], s.probe_position_m[1]);
        let (b0, t0) = *self.start.get_or_insert((bottom, top));
        let opening_mm = ((top[1] - t0[1]) - (bottom[1] - b0[1])) * 1e3;
        // Per unit depth the force is N/m; per millimetre of width, N/mm.
        let load = -s.probe_force_n[1][1] * 1e-3;
        self.record.record(s, opening_mm, load, opening_mm > self.start_up_mm, self.ctx)
    }

    fn frame(&mut self, frame: &Frame) -> anyhow::Result<()> {
        (self.ctx.on_frame)(frame)
    }
}

/// Slope dδ/dP of the least-squares line through the (load, opening) points
/// with opening in `window_mm`; its intercept absorbs the start-up.
fn compliance_over(opening: &[f64], load: &[f64], window_mm: (f64, f64)) -> Option<f64> {
    let points: Vec<(f64, f64)> = opening
        .iter()
        .zip(load)
        .take_while(|(&o, _)| o <= window_mm.1)
        .filter(|(&o, _)| o >= window_mm.0)
        .map(|(&o, &l)| (l, o))
        .collect();
    crate::reduction::least_squares_slope(&points).filter(|c| *c > 0.0)
}

impl VirtualTest for DoubleCantileverBeam {
    fn name(&self) -> &'static str {
        "dcb"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &PROPERTIES
    }

    /// 10.6 s where a UT on the same packing takes 0.2 s (the quick budget of
    /// `reproduce`).
    fn relative_cost(&self) -> f64 {
        50.0
    }

    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
        build_scene(parameters, seed)
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        let parameters = ctx.parameters.clone();
        let d = DcbConfig::of(&parameters);
        let arm =
            adherend::material(parameters.joint.adherend_names().1).map_err(|e| TestError::Setup(e.to_string()))?;
        // The layer first: its stiffness is the arms' foundation, its G sets the time scale.
        let (layer_outcome, ts) = traction_separation::run(Direction::Normal, engine, ctx)?;
        let layer = layer_from(&layer_outcome.curve, ts)?;
        let beam = beam_on_foundation(&parameters, &arm, &layer);
        let compliance = beam.compliance_m_per_n_per_m();
        let initiation_opening_m = compliance * beam.load_at_energy_release_rate(layer.fracture_energy_j_m2);
        // The elastic window: up to the load at which the crack-tip traction reaches
        // ELASTIC_TRACTION_FRACTION of the layer's peak.
        let elastic_load = ELASTIC_TRACTION_FRACTION * layer.peak_traction_pa
            / (layer.stiffness_pa_per_m * beam.crack_tip_opening_m_per_n_per_m());
        let window_mm = (START_UP_FRACTION * compliance * elastic_load * 1e3, compliance * elastic_load * 1e3);

        let mut scene = build_scene(&parameters, ctx.seed)?;
        ctx.apply_effects(&mut scene, "dcb", super::interface::joint_strain_rate(&parameters));
        let mut solver = parameters.solver.clone();
        if solver.density_scale.value().is_none() {
            solver.density_scale = crate::config::AutoOr::Value(density_scale(
                &parameters,
                &arm,
                initiation_opening_m,
                window_mm.1 * 1e-3,
            ));
        }
        let speed = parameters.joint.load_speed_m_s;
        let stepping = timestep::choose(&scene, &solver, speed);
        let steps_per_mm = 1e-3 / (speed * stepping.timestep_s);
        let (velocities, spins) = arm_motion(&scene, &parameters, &beam, speed);
        let protocol = Protocol {
            motions: vec![
                GroupMotion { group: PIN_BOTTOM.into(), velocity_m_s: [0.0, -0.5 * speed] },
                GroupMotion { group: PIN_TOP.into(), velocity_m_s: [0.0, 0.5 * speed] },
            ],
            initial_velocity_m_s: velocities,
            initial_spin_rad_s: spins,
            // A pin passes no moment: once the crack-tip zone softens, the arm
            // ends turn faster than the elastic rate they start on.
            turning_freely: vec![PIN_BOTTOM.into(), PIN_TOP.into()],
            probes: vec![PIN_BOTTOM.into(), PIN_TOP.into()],
            sample_every_steps: ((d.dcb_sample_opening_mm * steps_per_mm).round() as u64).max(1),
            frame_every_steps: ctx
                .frames
                .map(|n| ((d.dcb_max_opening_mm * steps_per_mm / n.max(1) as f64).round() as u64).max(1)),
            max_steps: (1.05 * d.dcb_max_opening_mm * steps_per_mm).ceil() as u64,
            ..Protocol::with_stepping("dcb", &parameters.solver, &scene, &stepping)
        };
        let mut gauge = LoadGauge {
            start: None,
            start_up_mm: window_mm.0,
            record: LoadCurve::new("opening", d.dcb_max_opening_mm, d.dcb_stop_fraction_of_peak, d.dcb_width_mm),
            ctx,
        };
        let run = engine.run(&scene, &protocol, &mut gauge)?;
        let curve = gauge.record.into_curve();
        let opening = curve.column("opening_mm").unwrap_or_default();
        let load = curve.column("load_n_per_mm").unwrap_or_default();
        let (peak_k, peak) = load
            .iter()
            .copied()
            .enumerate()
            .filter(|&(k, _)| opening[k] > window_mm.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::NAN));

        let c0 = compliance_over(&opening, &load, window_mm); // mm per N/mm
        let cbbm = c0.and_then(|c0| {
            let p_si: Vec<f64> = load.iter().map(|l| l * 1e3).collect();
            let d_si: Vec<f64> = opening.iter().map(|o| o * 1e-3).collect();
            crate::reduction::cbbm::cbbm_dcb(
                &p_si,
                &d_si,
                c0 * 1e-6,
                beam.a_m,
                beam.h_m,
                crate::reduction::cbbm::ArmModuli::isotropic(beam.e_pa, beam.g_pa),
            )
        });
        // G_IC: the mean of the R-curve over propagation (after the peak, load above half of it).
        // Only once the curve goes on past its peak is there any propagation.
        let propagated = peak_k + 1 < load.len();
        let g_ic = cbbm.as_ref().filter(|_| propagated).and_then(|c| {
            crate::reduction::cbbm::propagation_mean(&load, peak_k, peak, PLATEAU_LOAD_FRACTION, |k| {
                Some(c.energy_release_rate_j_m2[k] * 1e-3)
            })
        });

        // The same reduction on the beam-on-foundation compliance: CBBM's crack-length
        // correction Δ (Wang & Williams) knows the arms' root rotation but not the soft
        // layer's, which lets the arms bend 1/λ beyond the tip (about 22 mm here
        // against Δ ≈ 1.7 mm), so CBBM overstates G by about (a + 1/λ)/(a + Δ).
        // Each point's equivalent crack is where the theory, scaled to the measured
        // C₀, has that point's compliance.
        let g_foundation = c0.filter(|_| propagated).and_then(|c0| {
            let scale = compliance * 1e6 / c0;
            crate::reduction::cbbm::propagation_mean(&load, peak_k, peak, PLATEAU_LOAD_FRACTION, |k| {
                let c = opening[k] / load[k] * 1e-6 * scale;
                (load[k] > 0.0)
                    .then(|| beam.crack_length_at_compliance(c))
                    .flatten()
                    .map(|a| beam.energy_release_rate(load[k] * 1e3, a) * 1e-3)
            })
        });

        let values = [
            Some(peak).filter(|v| v.is_finite()),
            Some(peak * d.dcb_width_mm).filter(|v| v.is_finite()),
            opening.get(peak_k).copied(),
            c0,
            Some(compliance * 1e6), // m per N/m → mm per N/mm
            Some(layer.stiffness_pa_per_m * 1e-9),
            layer.reported_fracture_energy_n_per_mm,
            Some(window_mm.1),
            Some(initiation_opening_m * 1e3),
            g_ic,
            g_foundation,
            ts.map(|t| t.fracture_energy_n_per_mm),
        ];
        let props: BTreeMap<String, Option<f64>> = PROPERTIES.iter().map(|p| p.to_string()).zip(values).collect();
        let quasi_static = QuasiStatic::before_peak(&curve, peak_k, stepping.mass_scale, 0.0);
        Ok(TestOutcome {
            test: "dcb",
            labels: BTreeMap::new(),
            properties: props,
            curve,
            quasi_static,
            stepping,
            particles: scene.particles.len(),
            bonds: scene.bonds.len(),
            run,
            plot: PlotSpec {
                title: format!(
                    "DCB, a0 = {} mm, {} mm arms, {} particles",
                    d.dcb_crack_length_mm,
                    d.dcb_adherend_thickness_mm,
                    scene.particles.len()
                ),
                file: "load_opening.svg".into(),
                x_label: "load-line opening (mm)".into(),
                y_label: "load per width (N/mm)".into(),
                series: vec![PlotSeries { label: String::new(), x: "opening_mm".into(), y: "load_n_per_mm".into() }],
            },
        })
    }
}

/// The DCB of these parameters as beams on the layer's measured foundation:
/// each arm sees twice the layer's stiffness, since the layer opens by both
/// arms' deflections.
fn beam_on_foundation(p: &Parameters, arm: &adherend::AdherendMaterial, layer: &Layer) -> DcbOnFoundation {
    let (e, nu) = (arm.youngs_modulus_gpa * 1e9, arm.poisson_ratio);
    DcbOnFoundation {
        a_m: DcbConfig::of(p).dcb_crack_length_mm * 1e-3,
        h_m: DcbConfig::of(p).dcb_adherend_thickness_mm * 1e-3,
        e_pa: e,
        g_pa: e / (2.0 * (1.0 + nu)),
        foundation_pa_per_m: 2.0 * layer.stiffness_pa_per_m,
    }
}

/// The specimen starts on the velocity field of its static deflection at the
/// pins' speed: the arms' sections move and turn with the beam-on-foundation
/// shape (fibres off the axis move along x with the section's spin), and the
/// adhesive follows the faces it joins, interpolated across the layer. With
/// that, the pins can start at full speed without a jolt.
fn arm_motion(scene: &Scene, p: &Parameters, beam: &DcbOnFoundation, speed: f64) -> (Vec<[f64; 2]>, Vec<f64>) {
    let (_, load_line) = geometry(p);
    let load_line_deflection = beam.arm_deflection(0.0).0;
    let axis = |group: &str| {
        let members = scene.group(group);
        members.iter().map(|&i| scene.particles[i as usize].position_m[1]).sum::<f64>() / members.len().max(1) as f64
    };
    let (bottom_axis, top_axis) = (axis(ADHEREND_BOTTOM), axis(ADHEREND_TOP));
    // Velocity and spin of arm `sign` (+1 top, −1 bottom) at (x, y).
    let field = |sign: f64, axis_y: f64, x: f64, y: f64| {
        let (w, slope) = beam.arm_deflection(x - load_line);
        let scale = sign * 0.5 * speed / load_line_deflection;
        let spin = scale * slope;
        ([-spin * (y - axis_y), scale * w], spin)
    };
    let thickness = p.joint.adhesive_thickness_mm * 1e-3;
    let mut v = vec![[0.0, 0.0]; scene.particles.len()];
    let mut spin = vec![0.0; scene.particles.len()];
    for (group, sign, axis_y) in [(ADHEREND_TOP, 1.0, top_axis), (ADHEREND_BOTTOM, -1.0, bottom_axis)] {
        for &i in scene.group(group) {
            let q = scene.particles[i as usize].position_m;
            (v[i as usize], spin[i as usize]) = field(sign, axis_y, q[0], q[1]);
        }
    }
    for &i in scene.group(ADHESIVE) {
        let q = scene.particles[i as usize].position_m;
        let eta = (q[1] / thickness).clamp(0.0, 1.0);
        let (vb, sb) = field(-1.0, bottom_axis, q[0], 0.0);
        let (vt, st) = field(1.0, top_axis, q[0], thickness);
        v[i as usize] = [(1.0 - eta) * vb[0] + eta * vt[0], (1.0 - eta) * vb[1] + eta * vt[1]];
        spin[i as usize] = (1.0 - eta) * sb + eta * st;
    }
    (v, spin)
}
