//! `--test enf`: the end-notched flexure test (mode II, three-point bending,
//! paper §4.3, Fig. 13(b)). Geometry after ASTM D7905 (span 2L = 100 mm,
//! a₀ = 30 mm from the support at the cracked end) with the paper's 3 mm
//! aluminium arms and 0.56 mm bond line, as de Moura, Campilho & Gonçalves
//! (Int. J. Solids Struct. 46, 2009) test bonded joints. The pre-crack is the
//! bond line left empty. Two fixed discs under the bottom arm are the
//! supports and a disc on the top arm at mid-span is the load nose, each tied
//! to its arm by a "roller" bond: stiff along the line of centres, nearly
//! free in shear and bending, so the arms may slide and rotate over them (a
//! prescribed particle of the arm itself would clamp its rotation and pin it
//! along x, which ties the bottom fibre between the supports). The nose moves
//! down at `joint.load_speed_m_s`. G_IIc comes from the load–deflection curve
//! by the ENF compliance-based beam method, next to the interlaminar shear
//! model's value for the same parameters.
//!
//! The adhesive's shear modulus is so low (k_s = G_a/t ≈ 0.6 GPa/m against
//! E·h = 2·10⁸ N/m of an arm: shear-lag length ≈ 200 mm) that the bonded
//! arms are only partly coupled, and under the nose the top arm sinks into
//! the layer (k_n ≈ 1.4 GPa/m, 1/λ ≈ 19 mm). The perfectly bonded beam
//! theory C = (3a³ + 2L³)/(8EBh³) + 3L/(10GBh) is therefore far off (0.0221
//! against 0.099 mm per N/mm for the default geometry); the beam theory
//! this test reports is the two Timoshenko arms on an elastic interface
//! ([`crate::joint_theory::enf_compliance_on_interface`]), with the roller links'
//! small lateral and rotational stiffness. Its k_s and k_n are the initial
//! slopes of the `shear` and `normal` interlaminar models for the same
//! parameters, whose rigid rows are discs of the layer's r_min like the
//! skin the arms carry, so the interface is the same.
//!
//! The empty pre-crack's faces touch at 3–5 N/mm (default geometry);
//! from there the arms press on each other through the soft contact and the
//! curve stiffens, so the initial compliance is fitted below that load. The
//! specimen starts on the velocity field of the beam model's static solution,
//! so the density scale the span's bending period allows gives a
//! quasi-static load from the start.
//!
//! Measured (seed 1): the default specimen's initial compliance is 0.102 mm
//! per N/mm, 3.6 % above the model, though the run loads 10 mm in four
//! bending periods and so crosses the 0.3 mm elastic start quickly
//! (tests/enf.rs checks a shorter specimen loaded slowly: −2.6 %).
//!
//! Still open: the default run takes about 200 s (166 000 steps of 6978
//! particles: the aluminium lattice sets the timestep, the span's period the
//! density scale). With the arms this loosely coupled the
//! slip at the crack tip stays far below the shear model's 2.4 mm at its
//! peak: the elastic arms carry about 200 N/mm at 10 mm with the layer still
//! intact, so the default run has no peak and no G_IIc (the paper's
//! aluminium yields near 4 mm; its ENF did not give a clean mode II either).
//! And with the crack faces in contact after closure, the CBBM's E_f (fitted
//! to the open-crack compliance) does not describe the rest of the curve.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use native_dem::laws::SoftBondParams;

use super::interface::{Curve, PlotSeries, PlotSpec, QuasiStatic, TestContext, TestError, TestOutcome, VirtualTest};
use super::load_curve::LoadCurve;
use super::traction_separation::{self, Direction};
use crate::adherend::{self, AdherendMaterial};
use crate::config::{self, Parameters, SectionConfig};
use crate::engine::{Control, Engine, Frame, GroupMotion, Observer, Protocol, Sample};
use crate::joint_theory::{Arm, EnfInterfaceModel, EnfInterfaceSolution};
use crate::scene::{Scene, SceneBond, SceneParticle};
use crate::specimen::joint::{self, AdherendSpec, JointGeometry, ADHEREND_BOTTOM, ADHEREND_TOP, ADHESIVE};
use crate::timestep;

pub struct EndNotchedFlexure;

pub fn create() -> Box<dyn VirtualTest> {
    Box::new(EndNotchedFlexure)
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EnfConfig {
    pub enf_half_span_mm: f64,
    pub enf_overhang_mm: f64,
    pub enf_adherend_thickness_mm: f64,
    pub enf_crack_length_mm: f64,
    pub enf_width_mm: f64,
    pub enf_adherend_rows: u32,
    pub enf_max_deflection_mm: f64,
    pub enf_stop_fraction_of_peak: f64,
    pub enf_sample_deflection_mm: f64,
    /// Periods of the span's first bending mode the load takes (sets the
    /// automatic density scale). 4 by default, fewer than the DCB's 20: the
    /// specimen starts on its static velocity field, so only changes of shape
    /// (crack faces touching, softening, crack growth) still excite it.
    /// Files written before it existed read 4.
    #[serde(default = "default_enf_load_bending_periods")]
    pub enf_load_bending_periods: f64,
}

fn default_enf_load_bending_periods() -> f64 {
    4.0
}

impl config::SectionConfig for EnfConfig {
    const NAME: &'static str = "enf";
    const RANK: u32 = 30;
    const DEFAULTS_TOML: &'static str = r#"
# End-notched flexure (mode II, three-point bending). Geometry after ASTM
# D7905 (span 2L = 100 mm, a0 = 30 mm from the support at the cracked end)
# with the 3 mm aluminium arms and 0.56 mm bond line of the paper's joints
# (as de Moura, Campilho & Goncalves 2009 test bonded ENF). The overhangs are
# shorter than the standard's (it asks for a longer specimen) to save
# particles. The pre-crack is the bond line left empty, so its faces are apart
# until the load closes the gap (about 3 N/mm here). Perfectly bonded beam
# theory gives 0.0221 mm per N/mm for this geometry; the soft bond line makes
# it about five times as compliant (see src/virtual_tests/enf.rs). Loads are
# per unit width and also scaled to enf_width_mm.
enf_half_span_mm = 50.0           # L, half the distance between the supports
enf_overhang_mm = 10.0            # specimen beyond each support
enf_adherend_thickness_mm = 3.0   # each arm
enf_crack_length_mm = 30.0        # initial crack a0, from the support at the cracked end
enf_width_mm = 25.0               # specimen width the loads are scaled to (ASTM D7905: 20-25 mm)
enf_adherend_rows = 6             # disc rows through each arm
enf_max_deflection_mm = 10.0      # stop at this load-point deflection regardless
enf_stop_fraction_of_peak = 0.5   # stop once the load has fallen below this fraction of the peak
enf_sample_deflection_mm = 0.02   # deflection increment between recorded curve points
enf_load_bending_periods = 4.0    # the load takes this many periods of the span's first bending mode (sets the auto density scale)
"#;

    fn check(&self, rules: &config::Check) -> Result<(), config::ConfigError> {
        rules.positive("enf.enf_half_span_mm", self.enf_half_span_mm)?;
        rules.rule("enf.enf_overhang_mm", self.enf_overhang_mm, self.enf_overhang_mm >= 0.0, "must be ≥ 0")?;
        rules.positive("enf.enf_adherend_thickness_mm", self.enf_adherend_thickness_mm)?;
        rules.rule(
            "enf.enf_crack_length_mm",
            self.enf_crack_length_mm,
            self.enf_crack_length_mm > 0.0 && self.enf_crack_length_mm < self.enf_half_span_mm,
            "must be > 0 and shorter than enf.enf_half_span_mm (the crack tip lies between the support and the load)",
        )?;
        rules.positive("enf.enf_width_mm", self.enf_width_mm)?;
        rules.rule(
            "enf.enf_adherend_rows",
            self.enf_adherend_rows as f64,
            self.enf_adherend_rows >= 3,
            "must be ≥ 3 (a beam needs rows to bend)",
        )?;
        rules.positive("enf.enf_max_deflection_mm", self.enf_max_deflection_mm)?;
        rules.within("enf.enf_stop_fraction_of_peak", self.enf_stop_fraction_of_peak, 0.0, 1.0, "must be in [0, 1]")?;
        rules.rule(
            "enf.enf_load_bending_periods",
            self.enf_load_bending_periods,
            self.enf_load_bending_periods >= 1.0,
            "must be ≥ 1 (fewer periods and the load is a blow)",
        )?;
        rules.rule(
            "enf.enf_sample_deflection_mm",
            self.enf_sample_deflection_mm,
            self.enf_sample_deflection_mm > 0.0 && self.enf_sample_deflection_mm < self.enf_max_deflection_mm,
            "must be > 0 and below enf.enf_max_deflection_mm",
        )?;
        Ok(())
    }
}

crate::register_test_section!(EnfConfig);

pub const LOAD_NOSE: &str = "load_nose";
pub const SUPPORTS: &str = "supports";

/// The nose starts at full speed: the inertial spike of the first moments is
/// over once the deflection passes this fraction of the maximum.
const START_UP_FRACTION: f64 = 0.02;
/// Fraction of the peak load above which the CBBM R-curve counts as propagation (its plateau).
const PLATEAU_LOAD_FRACTION: f64 = 0.5;
/// The initial compliance is fitted below this fraction of the peak load ...
const COMPLIANCE_FIT_PEAK_FRACTION: f64 = 0.4;
/// ... and below this fraction of the load at which the beam model's crack faces touch.
const COMPLIANCE_FIT_CLOSURE_FRACTION: f64 = 0.8;
/// The interlaminar models' initial stiffness: fitted between these fractions of their peak traction.
const STIFFNESS_FIT_TRACTIONS: [f64; 2] = [0.05, 0.15];
/// Roller bonds: radius multiplier (their bending stiffness goes with its cube) ...
const ROLLER_RMUL: f64 = 0.05;
/// ... and normal-to-shear stiffness ratio. A short link under compression
/// is an inverted pendulum (lateral stiffness −N/d): its shear stiffness must
/// exceed that up to the largest load, here about 250 N/mm for the default
/// arms. The beam model carries the links' lateral and rotational stiffness.
const ROLLER_KRATIO: f64 = 200.0;

const PROPERTIES: [&str; 7] = [
    "peak_load_n_per_mm",
    "peak_load_n",
    "deflection_at_peak_mm",
    "initial_compliance_mm_per_n_per_mm",
    "beam_theory_compliance_mm_per_n_per_mm",
    "fracture_energy_n_per_mm",
    "fracture_energy_traction_separation_n_per_mm",
];

/// Positions along the specimen (m), from its free end at the cracked side.
struct Layout {
    joint: JointGeometry,
    supports: [f64; 2],
    load: f64,
}

fn layout(p: &Parameters) -> Layout {
    let n = &EnfConfig::of(p);
    let (bottom, top) = p.joint.adherend_names();
    let h = n.enf_adherend_thickness_mm * 1e-3;
    let (overhang, half_span) = (n.enf_overhang_mm * 1e-3, n.enf_half_span_mm * 1e-3);
    let length = 2.0 * (overhang + half_span);
    let supports = [overhang, overhang + 2.0 * half_span];
    Layout {
        joint: JointGeometry {
            bottom: AdherendSpec { material: bottom.into(), x0_m: 0.0, length_m: length, thickness_m: h },
            top: AdherendSpec { material: top.into(), x0_m: 0.0, length_m: length, thickness_m: h },
            bond_from_m: supports[0] + n.enf_crack_length_mm * 1e-3,
            bond_to_m: length,
            adherend_rows: n.enf_adherend_rows as usize,
        },
        supports,
        load: overhang + half_span,
    }
}

/// A bond stiff along the line of centres (like a lattice bond), nearly free
/// in shear and bending, never breaking: a roller.
fn roller_bond(lattice: &SoftBondParams) -> SoftBondParams {
    SoftBondParams { emod_pa: lattice.emod_pa / ROLLER_RMUL, kratio: ROLLER_KRATIO, rmul: ROLLER_RMUL, ..*lattice }
}

pub fn build_scene(p: &Parameters, seed: u64) -> Result<Scene, TestError> {
    let l = layout(p);
    let mut scene = joint::bonded_joint(p, &l.joint, seed).map_err(|e| TestError::Setup(e.to_string()))?;
    let arm = adherend::material(&l.joint.bottom.material).map_err(|e| TestError::Setup(e.to_string()))?;
    let roller = scene.bond_materials.len() as u16;
    scene.bond_materials.push(roller_bond(&arm.lattice_bond().map_err(|e| TestError::Setup(e.to_string()))?));
    // Supports under the bottom face of the bottom arm, the nose on the top face of the top arm.
    let mut supports = Vec::new();
    for (group, x, below) in
        [(ADHEREND_BOTTOM, l.supports[0], true), (ADHEREND_BOTTOM, l.supports[1], true), (ADHEREND_TOP, l.load, false)]
    {
        let members = scene.group(group);
        let face = members.iter().map(|&i| scene.particles[i as usize].position_m[1]).fold(
            if below { f64::INFINITY } else { f64::NEG_INFINITY },
            |a, y| if below { a.min(y) } else { a.max(y) },
        );
        let r = scene.particles[members[0] as usize].radius_m;
        let nearest = members
            .iter()
            .copied()
            .filter(|&i| (scene.particles[i as usize].position_m[1] - face).abs() < 0.1 * r)
            .min_by(|&a, &b| {
                let d = |k: u32| (scene.particles[k as usize].position_m[0] - x).abs();
                d(a).total_cmp(&d(b))
            })
            .ok_or_else(|| TestError::Setup(format!("ENF arm `{group}` has no particles")))?;
        let q = scene.particles[nearest as usize].clone();
        let id = scene.particles.len() as u32;
        scene.particles.push(SceneParticle {
            position_m: [q.position_m[0], q.position_m[1] + if below { -2.0 } else { 2.0 } * q.radius_m],
            ..q
        });
        scene.bonds.push(SceneBond { i: nearest, j: id, material: roller });
        if below {
            supports.push(id);
        } else {
            scene.groups.insert(LOAD_NOSE.into(), vec![id]);
        }
    }
    scene.groups.insert(SUPPORTS.into(), supports);
    Ok(scene)
}

/// Density scale that makes the loading last `enf.enf_load_bending_periods`
/// first bending periods of the span with the arms side by side,
/// T₁ = 2π/ω, ω = (π/2L)²·c·h/√12, c = √(E/ρ).
fn density_scale(p: &Parameters, arm: &AdherendMaterial) -> f64 {
    let n = &EnfConfig::of(p);
    let (span, h) = (2.0 * n.enf_half_span_mm * 1e-3, n.enf_adherend_thickness_mm * 1e-3);
    let c = (arm.youngs_modulus_gpa * 1e9 / arm.density_kg_m3).sqrt();
    let omega = (std::f64::consts::PI / span).powi(2) * c * h / 12f64.sqrt();
    let period = 2.0 * std::f64::consts::PI / omega;
    let load_time = n.enf_max_deflection_mm * 1e-3 / p.joint.load_speed_m_s;
    ((load_time / n.enf_load_bending_periods / period).powi(2)).max(1.0)
}

/// Initial stiffness (Pa/m) of an interlaminar model's traction–separation
/// curve: least squares with intercept (it absorbs the start-up) over the
/// rising part between `STIFFNESS_FIT_TRACTIONS` of the peak.
pub fn initial_stiffness_pa_per_m(curve: &Curve) -> Option<f64> {
    let (s, t) = (curve.column("separation_mm")?, curve.column("traction_mpa")?);
    let (peak_k, &peak) = t.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let first_above = |level: f64| (0..=peak_k).find(|&k| t[k] >= level * peak);
    let (from, to) = (first_above(STIFFNESS_FIT_TRACTIONS[0])?, first_above(STIFFNESS_FIT_TRACTIONS[1])?);
    let points: Vec<(f64, f64)> = (from..=to).map(|k| (s[k], t[k])).collect();
    // MPa per mm = 10⁹ Pa/m.
    crate::reduction::least_squares_slope(&points).map(|k| k * 1e9)
}

/// The beam model of this specimen for interface stiffnesses k_s, k_n (Pa/m).
pub fn interface_model(p: &Parameters, scene: &Scene, k_s: f64, k_n: f64) -> Result<EnfInterfaceModel, TestError> {
    let l = layout(p);
    let thickness = p.joint.adhesive_thickness_mm * 1e-3;
    let arm = |group: &str, spec: &AdherendSpec, face: f64| -> Result<Arm, TestError> {
        let m = adherend::material(&spec.material).map_err(|e| TestError::Setup(e.to_string()))?;
        let members = scene.group(group);
        let centroid =
            members.iter().map(|&i| scene.particles[i as usize].position_m[1]).sum::<f64>() / members.len() as f64;
        let e = m.youngs_modulus_gpa * 1e9;
        Ok(Arm {
            thickness_m: spec.thickness_m,
            youngs_modulus_pa: e,
            shear_modulus_pa: e / (2.0 * (1.0 + m.poisson_ratio)),
            face_offset_m: (face - centroid).abs(),
        })
    };
    Ok(EnfInterfaceModel {
        length_m: l.joint.bottom.length_m,
        supports_m: l.supports,
        load_m: l.load,
        bond_from_m: l.joint.bond_from_m,
        bond_to_m: l.joint.bond_to_m,
        bottom: arm(ADHEREND_BOTTOM, &l.joint.bottom, 0.0)?,
        top: arm(ADHEREND_TOP, &l.joint.top, thickness)?,
        adhesive_thickness_m: thickness,
        shear_stiffness_pa_per_m: k_s,
        normal_stiffness_pa_per_m: k_n,
        point_springs: roller_springs(scene)?,
    })
}

/// The roller links as the beam model sees them: a lateral spring k_s·A at
/// the point where the link meets the arm's outer face (the arm disc's lever
/// is its radius), and a rotational spring k_n·I.
fn roller_springs(scene: &Scene) -> Result<Vec<crate::joint_theory::PointSpring>, TestError> {
    let roller = scene.bond_materials.len() as u16 - 1;
    let mut springs = Vec::new();
    for b in scene.bonds.iter().filter(|b| b.material == roller) {
        let (arm_disc, anchor) = (&scene.particles[b.i as usize], &scene.particles[b.j as usize]);
        let top = scene.group(ADHEREND_TOP).contains(&b.i);
        let group = if top { ADHEREND_TOP } else { ADHEREND_BOTTOM };
        let members = scene.group(group);
        let centroid =
            members.iter().map(|&i| scene.particles[i as usize].position_m[1]).sum::<f64>() / members.len() as f64;
        let d = ((arm_disc.position_m[0] - anchor.position_m[0]).powi(2)
            + (arm_disc.position_m[1] - anchor.position_m[1]).powi(2))
        .sqrt();
        let law = native_dem::laws::SoftBond::new(
            &scene.bond_materials[roller as usize],
            arm_disc.radius_m,
            anchor.radius_m,
            d,
        );
        let outward = (anchor.position_m[1] - arm_disc.position_m[1]).signum();
        springs.push(crate::joint_theory::PointSpring {
            x_m: arm_disc.position_m[0],
            top,
            y_offset_m: arm_disc.position_m[1] - centroid + outward * law.lever_i * d,
            axial_n_per_m: law.shear_stiffness(),
            rotational_n_m_per_rad: law.bending_stiffness(),
        });
    }
    if springs.len() != 3 {
        return Err(TestError::Setup(format!("the ENF scene has {} roller links, not 3", springs.len())));
    }
    Ok(springs)
}

/// Initial velocities and spins: the beam model's static field under a load
/// rising at the rate that moves its load point at `speed`. Across the
/// adhesive the arms' face velocities are interpolated linearly.
fn static_motion(
    scene: &Scene,
    model: &EnfInterfaceModel,
    solution: &EnfInterfaceSolution,
    speed: f64,
) -> (Vec<[f64; 2]>, Vec<f64>) {
    let rate = speed / solution.compliance_m_per_n_per_m;
    let mut v = vec![[0.0, 0.0]; scene.particles.len()];
    let mut spin = vec![0.0; scene.particles.len()];
    let centroid = |group: &str| {
        let members = scene.group(group);
        members.iter().map(|&i| scene.particles[i as usize].position_m[1]).sum::<f64>() / members.len().max(1) as f64
    };
    let arms = [(ADHEREND_BOTTOM, false), (ADHEREND_TOP, true)];
    for (group, top) in arms {
        let yc = centroid(group);
        for &i in scene.group(group) {
            let q = scene.particles[i as usize].position_m;
            let [u, w, th] = solution.at(q[0], top);
            v[i as usize] = [rate * (u - (q[1] - yc) * th), rate * w];
            spin[i as usize] = rate * th;
        }
    }
    let t = model.adhesive_thickness_m;
    for &i in scene.group(ADHESIVE) {
        let q = scene.particles[i as usize].position_m;
        let [u1, w1, th1] = solution.at(q[0], false);
        let [u2, w2, th2] = solution.at(q[0], true);
        let (face1, face2) = (u1 - model.bottom.face_offset_m * th1, u2 + model.top.face_offset_m * th2);
        let eta = (q[1] / t).clamp(0.0, 1.0);
        v[i as usize] = [rate * (face1 + eta * (face2 - face1)), rate * (w1 + eta * (w2 - w1))];
        spin[i as usize] = rate * 0.5 * (th1 + th2);
    }
    (v, spin)
}

struct LoadGauge<'a, 'b> {
    start: Option<f64>,
    start_up_mm: f64,
    record: LoadCurve,
    ctx: &'a mut TestContext<'b>,
}

impl Observer for LoadGauge<'_, '_> {
    fn sample(&mut self, s: &Sample) -> Control {
        let nose = s.probe_position_m[0][1];
        let y0 = *self.start.get_or_insert(nose);
        // The supports stay put: the nose's travel is the load-point deflection.
        let deflection_mm = (y0 - nose) * 1e3;
        // The beam pushes the nose up; per unit depth the force is N/m, per millimetre of width N/mm.
        let load = s.probe_force_n[0][1] * 1e-3;
        self.record.record(s, deflection_mm, load, deflection_mm > self.start_up_mm, self.ctx)
    }

    fn frame(&mut self, frame: &Frame) -> anyhow::Result<()> {
        (self.ctx.on_frame)(frame)
    }
}

/// Runs an interlaminar model of the same layer without frames or progress.
/// Its rigid rows are discs of the layer's r_min, like the skin the joint's
/// arms carry (`joint::bonded_joint`), so its interface is the ENF's.
fn interlaminar(
    direction: Direction,
    engine: &mut dyn Engine,
    parameters: &Parameters,
    seed: u64,
    effects: &crate::effects::EffectSet,
) -> Result<(TestOutcome, Option<crate::reduction::traction_separation::TractionSeparation>), TestError> {
    let mut on_frame = |_: &Frame| Ok(());
    let on_progress = |_| {};
    let mut ctx =
        TestContext { parameters, seed, effects, frames: None, on_frame: &mut on_frame, on_progress: &on_progress };
    traction_separation::run(direction, engine, &mut ctx)
}

impl VirtualTest for EndNotchedFlexure {
    fn name(&self) -> &'static str {
        "enf"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &PROPERTIES
    }

    /// 17.6 s where a UT on the same packing takes 0.2 s (the quick budget of
    /// `reproduce`).
    fn relative_cost(&self) -> f64 {
        90.0
    }

    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
        build_scene(parameters, seed)
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        let parameters = ctx.parameters.clone();
        let n = EnfConfig::of(&parameters);
        let arm =
            adherend::material(parameters.joint.adherend_names().1).map_err(|e| TestError::Setup(e.to_string()))?;
        // The layer's stiffnesses first: the beam model and the initial field need them.
        let (shear, ts) = interlaminar(Direction::Shear, engine, &parameters, ctx.seed, ctx.effects)?;
        let (normal, _) = interlaminar(Direction::Normal, engine, &parameters, ctx.seed, ctx.effects)?;
        let stiffness = |o: &TestOutcome, what: &str| {
            initial_stiffness_pa_per_m(&o.curve)
                .ok_or_else(|| TestError::Setup(format!("the {what} interlaminar model gave no initial slope")))
        };
        let (k_s, k_n) = (stiffness(&shear, "shear")?, stiffness(&normal, "normal")?);

        let mut scene = build_scene(&parameters, ctx.seed)?;
        ctx.apply_effects(&mut scene, "enf", super::interface::joint_strain_rate(&parameters));
        let model = interface_model(&parameters, &scene, k_s, k_n)?;
        let solution = crate::joint_theory::enf_compliance_on_interface(&model)
            .ok_or_else(|| TestError::Setup("the ENF beam model is singular".into()))?;
        let mut solver = parameters.solver.clone();
        if solver.density_scale.value().is_none() {
            solver.density_scale = crate::config::AutoOr::Value(density_scale(&parameters, &arm));
        }
        let speed = parameters.joint.load_speed_m_s;
        let stepping = timestep::choose(&scene, &solver, speed);
        let steps_per_mm = 1e-3 / (speed * stepping.timestep_s);
        let (velocities, spins) = static_motion(&scene, &model, &solution, speed);
        let protocol = Protocol {
            motions: vec![
                GroupMotion { group: SUPPORTS.into(), velocity_m_s: [0.0, 0.0] },
                GroupMotion { group: LOAD_NOSE.into(), velocity_m_s: [0.0, -speed] },
            ],
            initial_velocity_m_s: velocities,
            initial_spin_rad_s: spins,
            probes: vec![LOAD_NOSE.into(), SUPPORTS.into()],
            sample_every_steps: ((n.enf_sample_deflection_mm * steps_per_mm).round() as u64).max(1),
            frame_every_steps: ctx
                .frames
                .map(|f| ((n.enf_max_deflection_mm * steps_per_mm / f.max(1) as f64).round() as u64).max(1)),
            max_steps: (1.05 * n.enf_max_deflection_mm * steps_per_mm).ceil() as u64,
            ..Protocol::with_stepping("enf", &parameters.solver, &scene, &stepping)
        };
        let mut gauge = LoadGauge {
            start: None,
            start_up_mm: START_UP_FRACTION * n.enf_max_deflection_mm,
            record: LoadCurve::new("deflection", n.enf_max_deflection_mm, n.enf_stop_fraction_of_peak, n.enf_width_mm),
            ctx,
        };
        let run = engine.run(&scene, &protocol, &mut gauge)?;
        let curve = gauge.record.into_curve();
        let deflection = curve.column("deflection_mm").unwrap_or_default();
        let load = curve.column("load_n_per_mm").unwrap_or_default();
        let start_up = START_UP_FRACTION * n.enf_max_deflection_mm;
        let (peak_k, peak) = load
            .iter()
            .copied()
            .enumerate()
            .filter(|&(k, _)| deflection[k] > start_up)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::NAN));

        // Where the empty pre-crack's faces would touch (N/mm): the curve stiffens from there.
        let closure_load = parameters.joint.adhesive_thickness_mm * 1e-3
            / solution.crack_closure_m_per_n_per_m.max(f64::MIN_POSITIVE)
            * 1e-3;
        let fit_limit = (COMPLIANCE_FIT_PEAK_FRACTION * peak).min(COMPLIANCE_FIT_CLOSURE_FRACTION * closure_load);
        // Initial compliance: least squares (with intercept, which absorbs the start-up) of
        // deflection on load over the elastic start, in mm per N/mm. That start can be
        // shorter than the start-up allowance of the peak search.
        let elastic: Vec<(f64, f64)> = (0..=peak_k.min(load.len().saturating_sub(1)))
            .filter(|&k| load[k] > 0.1 * fit_limit && load[k] < fit_limit)
            .map(|k| (load[k], deflection[k]))
            .collect();
        let c0 = crate::reduction::least_squares_slope(&elastic).filter(|c| *c > 0.0);
        let beam = solution.compliance_m_per_n_per_m * 1e6; // m per N/m → mm per N/mm
        let (e, nu) = (arm.youngs_modulus_gpa * 1e9, arm.poisson_ratio);
        let g_shear = e / (2.0 * (1.0 + nu));
        let (a0, h, half_span) =
            (n.enf_crack_length_mm * 1e-3, n.enf_adherend_thickness_mm * 1e-3, n.enf_half_span_mm * 1e-3);
        let cbbm = c0.and_then(|c0| {
            let p_si: Vec<f64> = load.iter().map(|l| l * 1e3).collect();
            let d_si: Vec<f64> = deflection.iter().map(|d| d * 1e-3).collect();
            crate::reduction::cbbm::cbbm_enf(
                &p_si,
                &d_si,
                c0 * 1e-6,
                a0,
                half_span,
                h,
                crate::reduction::cbbm::ArmModuli::isotropic(e, g_shear),
            )
        });
        // G_IIc: the mean of the R-curve over propagation (after the peak, load above half of it).
        let g_iic = cbbm.as_ref().and_then(|c| {
            crate::reduction::cbbm::propagation_mean(&load, peak_k, peak, PLATEAU_LOAD_FRACTION, |k| {
                Some(c.energy_release_rate_j_m2[k] * 1e-3)
            })
        });

        let values = [
            Some(peak).filter(|v| v.is_finite()),
            Some(peak * n.enf_width_mm).filter(|v| v.is_finite()),
            deflection.get(peak_k).copied(),
            c0,
            Some(beam),
            g_iic,
            ts.map(|t| t.fracture_energy_n_per_mm),
        ];
        let props: BTreeMap<String, Option<f64>> = PROPERTIES.iter().map(|p| p.to_string()).zip(values).collect();
        let quasi_static = QuasiStatic::before_peak(&curve, peak_k, stepping.mass_scale, 0.0);
        Ok(TestOutcome {
            test: "enf",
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
                    "ENF, 2L = {} mm, a0 = {} mm, {} mm arms, {} particles",
                    2.0 * n.enf_half_span_mm,
                    n.enf_crack_length_mm,
                    n.enf_adherend_thickness_mm,
                    scene.particles.len()
                ),
                file: "load_deflection.svg".into(),
                x_label: "load-point deflection (mm)".into(),
                y_label: "load per width (N/mm)".into(),
                series: vec![PlotSeries { label: String::new(), x: "deflection_mm".into(), y: "load_n_per_mm".into() }],
            },
        })
    }
}
