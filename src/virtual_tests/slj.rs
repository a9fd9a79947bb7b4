//! `--test slj`: the single-lap joint (paper §4.3, Figs. 15–17 and 19).
//! Two hexagonal-lattice adherends overlap by `slj_overlap_mm` with the
//! adhesive between them; a short tab at each outer end is clamped (moves
//! rigidly, cannot rotate) and the tabs separate at `joint.load_speed_m_s`.
//! The grips sit on each adherend's mid-plane, so the load path is eccentric
//! and the overlap rotates as in a real ISO 4587 specimen.
//!
//! Reports the load–displacement curve, the peak load per unit width and at
//! `slj_width_mm`, the failure mode (cohesive, adhesive or mixed, from where
//! the bonds broke along the overlap) and the elastic shear-stress
//! concentration along the overlap, for comparison with Goland–Reissner.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};

use super::interface::{PlotSeries, PlotSpec, QuasiStatic, TestContext, TestError, TestOutcome, VirtualTest};
use super::load_curve::LoadCurve;
use super::traction_separation::{self, Direction};
use crate::adherend;
use crate::config::{self, AutoOr, Parameters, SectionConfig};
use crate::engine::{BondView, Control, Engine, Frame, GroupMotion, Observer, Protocol, Sample};
use crate::scene::Scene;
use crate::specimen::joint::{
    self, AdherendSpec, JointGeometry, ADHEREND_BOTTOM, ADHEREND_TOP, ADHESIVE, INTERFACE_BOTTOM_BOND,
    INTERFACE_TOP_BOND,
};
use crate::timestep;

pub struct SingleLapJoint;

pub fn create() -> Box<dyn VirtualTest> {
    Box::new(SingleLapJoint)
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SljConfig {
    pub slj_overlap_mm: f64,
    pub slj_adherend_thickness_mm: f64,
    pub slj_free_length_mm: f64,
    pub slj_grip_length_mm: f64,
    pub slj_width_mm: f64,
    pub slj_adherend_rows: u32,
    pub slj_max_displacement_mm: f64,
    pub slj_stop_fraction_of_peak: f64,
    pub slj_sample_displacement_mm: f64,
    pub slj_adherend_mass_factor: f64,
}

impl config::SectionConfig for SljConfig {
    const NAME: &'static str = "slj";
    const RANK: u32 = 20;
    const DEFAULTS_TOML: &'static str = r#"
# Single-lap joint after ISO 4587 (the paper gives no dimensions): 1.6 mm
# adherends, 12.5 mm overlap, 112.5 mm between the grips. Loads are per unit
# width and also scaled to slj_width_mm.
slj_overlap_mm = 12.5              # overlap length
slj_adherend_thickness_mm = 1.6    # each adherend
slj_free_length_mm = 50.0          # adherend length between grip and overlap
slj_grip_length_mm = 1.0           # clamped tab modelled at each end (moves rigidly, cannot rotate)
slj_width_mm = 25.0                # specimen width the loads are scaled to
slj_adherend_rows = 4              # disc rows through each adherend
slj_max_displacement_mm = 8.0      # stop at this grip displacement regardless
slj_stop_fraction_of_peak = 0.2    # stop once the load has fallen below this fraction of the peak
slj_sample_displacement_mm = 0.01  # grip-displacement increment between recorded curve points
slj_adherend_mass_factor = 4.0     # adherend discs this many times heavier than the density scale makes them (cohesive interfaces only; 1 = off)
"#;

    fn check(&self, rules: &config::Check) -> Result<(), config::ConfigError> {
        rules.positive("slj.slj_overlap_mm", self.slj_overlap_mm)?;
        rules.positive("slj.slj_adherend_thickness_mm", self.slj_adherend_thickness_mm)?;
        rules.positive("slj.slj_free_length_mm", self.slj_free_length_mm)?;
        rules.positive("slj.slj_grip_length_mm", self.slj_grip_length_mm)?;
        rules.positive("slj.slj_width_mm", self.slj_width_mm)?;
        rules.rule(
            "slj.slj_adherend_rows",
            self.slj_adherend_rows as f64,
            self.slj_adherend_rows >= 2,
            "must be ≥ 2",
        )?;
        rules.positive("slj.slj_max_displacement_mm", self.slj_max_displacement_mm)?;
        rules.within("slj.slj_stop_fraction_of_peak", self.slj_stop_fraction_of_peak, 0.0, 1.0, "must be in [0, 1]")?;
        rules.positive("slj.slj_sample_displacement_mm", self.slj_sample_displacement_mm)?;
        rules.rule(
            "slj.slj_adherend_mass_factor",
            self.slj_adherend_mass_factor,
            self.slj_adherend_mass_factor >= 1.0 && self.slj_adherend_mass_factor.is_finite(),
            "must be a finite number ≥ 1",
        )?;
        Ok(())
    }
}

crate::register_test_section!(SljConfig);

pub const GRIP_BOTTOM: &str = "grip_bottom";
pub const GRIP_TOP: &str = "grip_top";

/// The load must take this many transits of an axial wave along the joint
/// (grip to grip and back) before it peaks. The load path is axial and local
/// damping takes out the slower bending of the free adherends: measured
/// against an unscaled run (docs/joints.md), 80 transits to 1 mm kept the
/// curve within 0.3 % beyond 1.5 mm and 5 % below it, at a tenth of the steps.
const LOAD_TRANSITS: f64 = 80.0;
/// Grip displacement (m) taken for the peak when the `shear` model of the
/// same layer does not reach one.
const FALLBACK_PEAK_DISPLACEMENT_M: f64 = 1e-3;
/// The elastic shear-stress distribution is read once the grips have moved this far (mm).
pub const ELASTIC_PROBE_DISPLACEMENT_MM: f64 = 0.2;
/// Before this fraction of the largest displacement the load is start-up:
/// it does not count for the peak's stop rule.
const START_UP_FRACTION: f64 = 0.02;
/// Along the overlap, the failure is classified in this many equal cells.
const FAILURE_CELLS: usize = 25;
/// A cell failed adhesively when one interface lost at least this fraction of its bonds there.
const ADHESIVE_CELL_BROKEN_FRACTION: f64 = 0.5;
/// Adhesive-failure share of the overlap above which the joint failed adhesively
/// (below one minus it, cohesively; mixed in between).
const FAILURE_MODE_SHARE: f64 = 0.8;

const PROPERTIES: [&str; 8] = [
    "peak_load_n_per_mm",
    "peak_load_n",
    "displacement_at_peak_mm",
    "initial_stiffness_n_per_mm_per_mm",
    "energy_to_failure_n_mm_per_mm",
    "interface_failure_fraction",
    "adhesive_failure_fraction",
    "shear_peak_to_average",
];

/// Where the overlap lies (m) along x.
struct Layout {
    geometry: JointGeometry,
    grip_m: f64,
}

fn layout(p: &Parameters) -> Layout {
    let l = &SljConfig::of(p);
    let (bottom, top) = p.joint.adherend_names();
    let h = l.slj_adherend_thickness_mm * 1e-3;
    let grip = l.slj_grip_length_mm * 1e-3;
    let free = l.slj_free_length_mm * 1e-3;
    let overlap = l.slj_overlap_mm * 1e-3;
    let length = grip + free + overlap;
    let bond_from = grip + free;
    Layout {
        geometry: JointGeometry {
            bottom: AdherendSpec { material: bottom.into(), x0_m: 0.0, length_m: length, thickness_m: h },
            top: AdherendSpec { material: top.into(), x0_m: bond_from, length_m: length, thickness_m: h },
            bond_from_m: bond_from,
            bond_to_m: bond_from + overlap,
            adherend_rows: l.slj_adherend_rows as usize,
        },
        grip_m: grip,
    }
}

pub fn build_scene(p: &Parameters, seed: u64) -> Result<Scene, TestError> {
    let Layout { geometry: g, grip_m } = layout(p);
    let mut scene = joint::bonded_joint(p, &g, seed).map_err(|e| TestError::Setup(e.to_string()))?;
    let x = |scene: &Scene, i: u32| scene.particles[i as usize].position_m[0];
    let bottom_end = g.bottom.x0_m + grip_m;
    let top_end = g.top.x0_m + g.top.length_m - grip_m;
    let grip_bottom: Vec<u32> =
        scene.group(ADHEREND_BOTTOM).iter().copied().filter(|&i| x(&scene, i) < bottom_end).collect();
    let grip_top: Vec<u32> = scene.group(ADHEREND_TOP).iter().copied().filter(|&i| x(&scene, i) > top_end).collect();
    if grip_bottom.is_empty() || grip_top.is_empty() {
        return Err(TestError::Setup(format!(
            "slj.slj_grip_length_mm = {} mm holds no adherend particles: make it at least one disc diameter ({:.3} mm)",
            SljConfig::of(p).slj_grip_length_mm,
            2e3 * joint::adherend_radius(g.bottom.thickness_m, g.adherend_rows)
        )));
    }
    scene.groups.insert(GRIP_BOTTOM.into(), grip_bottom);
    scene.groups.insert(GRIP_TOP.into(), grip_top);
    Ok(scene)
}

/// Density scale that keeps `LOAD_TRANSITS` axial-wave round trips along
/// the joint (2·L_total/c, c = √(E/ρ) of the catalogue density, before
/// `slj_adherend_mass_factor`) within the time to the peak. The peak
/// is expected where the `shear` interlaminar model of the same layer and
/// interfaces peaks: the soft adhesive takes nearly all of the grip
/// displacement as slip.
fn density_scale(p: &Parameters, stiffer: &adherend::AdherendMaterial, peak_displacement_m: f64) -> f64 {
    let l = &SljConfig::of(p);
    let length = (2.0 * (l.slj_grip_length_mm + l.slj_free_length_mm) + l.slj_overlap_mm) * 1e-3;
    let c = (stiffer.youngs_modulus_gpa * 1e9 / stiffer.density_kg_m3).sqrt();
    let transit = 2.0 * length / c;
    let load_time = peak_displacement_m / p.joint.load_speed_m_s;
    ((load_time / LOAD_TRANSITS / transit).powi(2)).max(1.0)
}

/// The stiff adherends set the timestep and the soft layer the load, so
/// heavier adherend discs buy a longer step at little cost: measured on the
/// quick AL–AL joint, ×4 halved the steps (67 488 → 33 858) and moved the
/// peak by +0.6 %, against 2.0 % for the same steps saved by a four times
/// larger density scale of the whole joint (docs/joints.md). Not on a brittle
/// (parallel-bond) interface, whose peak rises with any extra mass.
fn make_adherends_heavier(scene: &mut Scene, factor: f64) {
    for group in [ADHEREND_BOTTOM, ADHEREND_TOP] {
        for i in scene.group(group).to_vec() {
            scene.particles[i as usize].density_kg_m3 *= factor;
        }
    }
}

struct LoadGauge<'a, 'b> {
    start: Option<(f64, f64)>,
    start_up_mm: f64,
    record: LoadCurve,
    displacement_mm: f64,
    /// The first frame past the elastic probe displacement, and the latest.
    elastic: Option<Frame>,
    last: Option<Frame>,
    frames_seen: u64,
    forward_every: Option<u64>,
    ctx: &'a mut TestContext<'b>,
}

impl Observer for LoadGauge<'_, '_> {
    fn sample(&mut self, s: &Sample) -> Control {
        let (bottom, top) = (s.probe_position_m[0][0], s.probe_position_m[1][0]);
        let (b0, t0) = *self.start.get_or_insert((bottom, top));
        let displacement_mm = ((top - t0) - (bottom - b0)) * 1e3;
        self.displacement_mm = displacement_mm;
        // Per unit depth the grip force is N/m; per millimetre of width, N/mm.
        let load = -s.probe_force_n[1][0] * 1e-3;
        self.record.record(s, displacement_mm, load, displacement_mm > self.start_up_mm, self.ctx)
    }

    fn frame(&mut self, frame: &Frame) -> anyhow::Result<()> {
        self.frames_seen += 1;
        if self.elastic.is_none() && self.displacement_mm >= ELASTIC_PROBE_DISPLACEMENT_MM {
            self.elastic = Some(frame.clone());
        }
        if let Some(k) = self.forward_every {
            if (self.frames_seen - 1) % k == 0 {
                (self.ctx.on_frame)(frame)?;
            }
        }
        self.last = Some(frame.clone());
        Ok(())
    }
}

impl VirtualTest for SingleLapJoint {
    fn name(&self) -> &'static str {
        "slj"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &PROPERTIES
    }

    /// 4–6 s where a UT on the same packing takes 0.2 s (the quick budget of
    /// `reproduce`): its stiff adherends set a short timestep.
    fn relative_cost(&self) -> f64 {
        25.0
    }

    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
        build_scene(parameters, seed)
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        let parameters = ctx.parameters.clone();
        let l = SljConfig::of(&parameters);
        let (bottom_name, top_name) = parameters.joint.adherend_names();
        let stiffer = [bottom_name, top_name]
            .iter()
            .map(|n| adherend::joint_material(&parameters.joint, n))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| TestError::Setup(e.to_string()))?
            .into_iter()
            .max_by(|a, b| {
                (a.youngs_modulus_gpa / a.density_kg_m3).total_cmp(&(b.youngs_modulus_gpa / b.density_kg_m3))
            })
            .expect("two adherends");
        let adhesion_bonds = adhesion_bonds(&parameters);
        let brittle = adhesion_bonds.iter().any(|&b| b);
        let mut scene = build_scene(&parameters, ctx.seed)?;
        ctx.apply_effects(&mut scene, "slj", super::interface::joint_strain_rate(&parameters));
        let mut solver = parameters.solver.clone();
        if solver.density_scale.value().is_none() {
            // A brittle (parallel-bond) interface lets go suddenly, and extra
            // mass then holds the crack shut: measured on PPA–PPA, the peak
            // rises 8 % at ×2.3 and 24 % at ×12.7 over the unscaled run.
            let scale = if brittle {
                1.0
            } else {
                let (_, shear) = traction_separation::run(Direction::Shear, engine, ctx)?;
                let peak_m = shear.map_or(FALLBACK_PEAK_DISPLACEMENT_M, |s| s.separation_at_peak_mm * 1e-3);
                density_scale(&parameters, &stiffer, peak_m)
            };
            solver.density_scale = AutoOr::Value(scale);
        }
        let Loading { protocol, stepping, frames_in_run } = loading(&parameters, &mut scene, &solver);
        let mut gauge = LoadGauge {
            start: None,
            start_up_mm: START_UP_FRACTION * l.slj_max_displacement_mm,
            record: LoadCurve::new(
                "displacement",
                l.slj_max_displacement_mm,
                l.slj_stop_fraction_of_peak,
                l.slj_width_mm,
            ),
            displacement_mm: 0.0,
            elastic: None,
            last: None,
            frames_seen: 0,
            forward_every: ctx.frames.map(|n| (frames_in_run / n.max(1) as u64).max(1)),
            ctx,
        };
        let run = engine.run(&scene, &protocol, &mut gauge)?;
        let (elastic, last) = (gauge.elastic.take(), gauge.last.take());
        let curve = gauge.record.into_curve();
        let displacement = curve.column("displacement_mm").unwrap_or_default();
        let load = curve.column("load_n_per_mm").unwrap_or_default();
        let (peak_k, peak) =
            load.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, f64::NAN));
        // The same reading as a lab's lap-shear curve gets.
        let stiffness = crate::reduction::lap_joint::lap_joint(&displacement, &load).and_then(|j| j.stiffness_per_mm);
        let energy: f64 =
            (1..load.len()).map(|k| 0.5 * (load[k] + load[k - 1]) * (displacement[k] - displacement[k - 1])).sum();
        let geometry = layout(&parameters).geometry;
        let failed = load.last().is_some_and(|&f| f < l.slj_stop_fraction_of_peak * peak);
        let surface = last.as_ref().filter(|_| failed).map(|f| failure_surface(&scene, f, &geometry, adhesion_bonds));
        let adhesive_share = surface.as_ref().map(|s| s.adhesive);
        let concentration = elastic.as_ref().and_then(|f| shear_peak_to_average(&scene, f, &geometry));
        let values = [
            Some(peak).filter(|v| v.is_finite()),
            Some(peak * l.slj_width_mm).filter(|v| v.is_finite()),
            displacement.get(peak_k).copied(),
            stiffness,
            failed.then_some(energy),
            surface.as_ref().map(|s| s.at_interface),
            adhesive_share,
            concentration,
        ];
        let properties: BTreeMap<String, Option<f64>> = PROPERTIES.iter().map(|p| p.to_string()).zip(values).collect();
        let mode = match adhesive_share {
            None => "not failed",
            Some(s) if s >= FAILURE_MODE_SHARE => "adhesive",
            Some(s) if s <= 1.0 - FAILURE_MODE_SHARE => "cohesive",
            Some(_) => "mixed",
        };
        let quasi_static = QuasiStatic::before_peak(&curve, peak_k, stepping.mass_scale, 0.0);
        Ok(TestOutcome {
            test: "slj",
            properties,
            labels: BTreeMap::from([("failure_mode".to_string(), mode.to_string())]),
            curve,
            quasi_static,
            stepping,
            particles: scene.particles.len(),
            bonds: scene.bonds.len(),
            run,
            plot: PlotSpec {
                title: format!(
                    "SLJ {bottom_name}–{top_name}, {} mm overlap, {} mm adhesive, {} particles",
                    l.slj_overlap_mm,
                    parameters.joint.adhesive_thickness_mm,
                    scene.particles.len()
                ),
                file: "load_displacement.svg".into(),
                x_label: "grip displacement (mm)".into(),
                y_label: "load per width (N/mm)".into(),
                series: vec![PlotSeries {
                    label: String::new(),
                    x: "displacement_mm".into(),
                    y: "load_n_per_mm".into(),
                }],
            },
        })
    }
}

/// How `run` steps the joint: its protocol, its stepping, and the frames
/// in a whole run.
pub struct Loading {
    pub protocol: Protocol,
    pub stepping: timestep::Stepping,
    pub frames_in_run: u64,
}

/// Whether each adherend (bottom, top) meets the adhesive through adhesion
/// bonds (a brittle, parallel-bond interface) rather than the adhesive's own.
fn adhesion_bonds(parameters: &Parameters) -> [bool; 2] {
    let (bottom_name, top_name) = parameters.joint.adherend_names();
    [bottom_name, top_name]
        .map(|n| adherend::material(n).is_ok_and(|m| matches!(m.interface, adherend::Interface::Adhesive { .. })))
}

/// The loading of `scene` (its adherends made heavier first, unless an
/// interface is brittle) with `solver`'s density scale fixed: what `run`
/// steps once it has chosen that scale.
pub fn loading(parameters: &Parameters, scene: &mut Scene, solver: &config::SolverConfig) -> Loading {
    let l = SljConfig::of(parameters);
    if !adhesion_bonds(parameters).iter().any(|&b| b) {
        make_adherends_heavier(scene, l.slj_adherend_mass_factor);
    }
    let speed = parameters.joint.load_speed_m_s;
    let stepping = timestep::choose(scene, solver, speed);
    let steps_per_mm = 1e-3 / (speed * stepping.timestep_s);
    let max_steps = (1.05 * l.slj_max_displacement_mm * steps_per_mm).ceil() as u64;
    let frame_every = ((ELASTIC_PROBE_DISPLACEMENT_MM * steps_per_mm).round() as u64).max(1);
    let frames_in_run = (max_steps / frame_every).max(1);
    let protocol = Protocol {
        motions: vec![
            GroupMotion { group: GRIP_BOTTOM.into(), velocity_m_s: [-0.5 * speed, 0.0] },
            GroupMotion { group: GRIP_TOP.into(), velocity_m_s: [0.5 * speed, 0.0] },
        ],
        initial_velocity_m_s: rigid_adherend_motion(scene, parameters, speed),
        probes: vec![GRIP_BOTTOM.into(), GRIP_TOP.into()],
        sample_every_steps: ((l.slj_sample_displacement_mm * steps_per_mm).round() as u64).max(1),
        frame_every_steps: Some(frame_every),
        max_steps,
        ..Protocol::with_stepping("slj", &parameters.solver, scene, &stepping)
    };
    Loading { protocol, stepping, frames_in_run }
}

/// The quasi-static velocity field of a joint whose adhesive is far softer
/// than its adherends: each adherend moves with its grip, the adhesive
/// shears linearly between them.
fn rigid_adherend_motion(scene: &Scene, p: &Parameters, speed: f64) -> Vec<[f64; 2]> {
    let t = p.joint.adhesive_thickness_mm * 1e-3;
    let mut v = vec![[0.0, 0.0]; scene.particles.len()];
    for &i in scene.group(ADHEREND_BOTTOM) {
        v[i as usize] = [-0.5 * speed, 0.0];
    }
    for &i in scene.group(ADHEREND_TOP) {
        v[i as usize] = [0.5 * speed, 0.0];
    }
    for &i in scene.group(ADHESIVE) {
        let y = scene.particles[i as usize].position_m[1].clamp(0.0, t);
        v[i as usize] = [speed * (y / t - 0.5), 0.0];
    }
    v
}

fn cell_of(x: f64, g: &JointGeometry) -> Option<usize> {
    let u = (x - g.bond_from_m) / (g.bond_to_m - g.bond_from_m);
    (0.0..1.0).contains(&u).then(|| ((u * FAILURE_CELLS as f64) as usize).min(FAILURE_CELLS - 1))
}

/// Where the joint came apart, as shares of the overlap (by cells along it).
struct FailureSurface {
    /// Cells where an interface lost at least half its bonds.
    at_interface: f64,
    /// Of those, cells where that interface is an adhesion (parallel) bond:
    /// the adhesive came off the adherend. A soft-bond (cohesive) interface
    /// is adhesive material, so a crack through it is cohesive failure next
    /// to the interface.
    adhesive: f64,
}

fn failure_surface(scene: &Scene, frame: &Frame, g: &JointGeometry, adhesion_bonds: [bool; 2]) -> FailureSurface {
    let material: HashMap<(u32, u32), u16> =
        scene.bonds.iter().map(|b| ((b.i.min(b.j), b.i.max(b.j)), b.material)).collect();
    // Per cell and interface (bottom, top): bonds, broken bonds.
    let mut counts = vec![[[0usize; 2]; 2]; FAILURE_CELLS];
    for (pair, &state) in frame.bond_pair.iter().zip(&frame.bond_state) {
        let key = (pair[0].min(pair[1]), pair[0].max(pair[1]));
        let side = match material.get(&key) {
            Some(&INTERFACE_BOTTOM_BOND) => 0,
            Some(&INTERFACE_TOP_BOND) => 1,
            _ => continue,
        };
        let x = 0.5 * (scene.particles[key.0 as usize].position_m[0] + scene.particles[key.1 as usize].position_m[0]);
        if let Some(c) = cell_of(x, g) {
            counts[c][side][0] += 1;
            counts[c][side][1] += usize::from(state == BondView::Broken as u8);
        }
    }
    let failed_sides: Vec<[bool; 2]> = counts
        .iter()
        .filter(|c| c[0][0] > 0 && c[1][0] > 0)
        .map(|c| c.map(|[n, broken]| broken as f64 >= ADHESIVE_CELL_BROKEN_FRACTION * n as f64))
        .collect();
    let cells = failed_sides.len().max(1) as f64;
    FailureSurface {
        at_interface: failed_sides.iter().filter(|f| f[0] || f[1]).count() as f64 / cells,
        adhesive: failed_sides.iter().filter(|f| (f[0] && adhesion_bonds[0]) || (f[1] && adhesion_bonds[1])).count()
            as f64
            / cells,
    }
}

/// Peak over mean adhesive shear strain along the overlap, from the slip
/// between the two adherend faces (u_top − u_bottom)/t per cell: with a
/// linear adhesive this is the shear-stress concentration that Volkersen and
/// Goland–Reissner predict.
fn shear_peak_to_average(scene: &Scene, frame: &Frame, g: &JointGeometry) -> Option<f64> {
    let slip = overlap_slip_profile(scene, frame, g);
    let cells: Vec<f64> = slip.iter().flatten().copied().collect();
    if cells.len() < FAILURE_CELLS / 2 {
        return None;
    }
    let mean = cells.iter().sum::<f64>() / cells.len() as f64;
    let peak = cells.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    (mean > 0.0).then(|| peak / mean)
}

/// Per cell along the overlap, the x slip (m) of the top adherend's face row over the bottom's.
pub fn overlap_slip_profile(scene: &Scene, frame: &Frame, g: &JointGeometry) -> Vec<Option<f64>> {
    let face_rows = |group: &str, top_face: bool| -> Vec<u32> {
        let members = scene.group(group);
        let y = |i: u32| scene.particles[i as usize].position_m[1];
        let face =
            members.iter().map(|&i| y(i)).fold(if top_face { f64::NEG_INFINITY } else { f64::INFINITY }, |a, b| {
                if top_face {
                    a.max(b)
                } else {
                    a.min(b)
                }
            });
        let r = members.first().map_or(0.0, |&i| scene.particles[i as usize].radius_m);
        members.iter().copied().filter(|&i| (y(i) - face).abs() < 0.1 * r).collect()
    };
    let mean_ux = |ids: &[u32]| -> Vec<Option<f64>> {
        let mut sum = vec![(0.0, 0usize); FAILURE_CELLS];
        for &i in ids {
            let x0 = scene.particles[i as usize].position_m[0];
            if let Some(c) = cell_of(x0, g) {
                sum[c].0 += frame.position_m[i as usize][0] - x0;
                sum[c].1 += 1;
            }
        }
        sum.into_iter().map(|(s, n)| (n > 0).then(|| s / n as f64)).collect()
    };
    let bottom = mean_ux(&face_rows(ADHEREND_BOTTOM, true));
    let top = mean_ux(&face_rows(ADHEREND_TOP, false));
    bottom.into_iter().zip(top).map(|(b, t)| Some(t? - b?)).collect()
}
