//! What a new virtual test takes: one file implementing `VirtualTest`. This
//! one, uniaxial compression of the UT bar, lives outside the library and is
//! written against the public trait only; inside the library the same file
//! would go in `src/virtual_tests/` with one line in its `REGISTRY` to get a
//! `--test` name. No engine changes: an engine receives a scene and a
//! protocol, plain data, and never a test name.
//!
//! It is also a physics check: the paper's soft bond is symmetric (κ = 1),
//! so the small-strain modulus in compression must match the one in tension.

mod common;

use std::collections::BTreeMap;

use gepdem::config::Parameters;
use gepdem::effects::EffectSet;
use gepdem::engine::{self, Control, Engine, EngineOptions, GroupMotion, InitialStretch, Observer, Sample};
use gepdem::scene::Scene;
use gepdem::timestep;
use gepdem::virtual_tests::{
    ut, Curve, PlotSeries, PlotSpec, QuasiStatic, TestContext, TestError, TestOutcome, VirtualTest,
};

/// The modulus is read as the secant up to this compressive strain.
const MODULUS_STRAIN: f64 = 0.01;

struct UniaxialCompression;

/// Engineering strain and stress of the gauge, compression positive.
struct Gauge {
    area_m2: f64,
    gauge_m: f64,
    rows: Vec<Vec<f64>>,
}

impl Observer for Gauge {
    fn sample(&mut self, s: &Sample) -> Control {
        let (left, right) = (s.probe_force_n[0], s.probe_force_n[1]);
        let (gauge_l, gauge_r) = (s.probe_position_m[2], s.probe_position_m[3]);
        let compression_mpa = -0.5 * (left[0] - right[0]) / self.area_m2 * 1e-6;
        let strain = 1.0 - (gauge_r[0] - gauge_l[0]) / self.gauge_m;
        self.rows.push(vec![strain, compression_mpa]);
        if strain >= 1.5 * MODULUS_STRAIN {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

impl VirtualTest for UniaxialCompression {
    fn name(&self) -> &'static str {
        "uc"
    }

    fn property_names(&self) -> &'static [&'static str] {
        &["compressive_modulus_mpa"]
    }

    fn build_scene(&self, parameters: &Parameters, seed: u64) -> Result<Scene, TestError> {
        ut::build_scene(parameters, seed)
    }

    fn run(&self, engine: &mut dyn Engine, ctx: &mut TestContext) -> Result<TestOutcome, TestError> {
        let parameters = ctx.parameters.clone();
        let scene = self.build_scene(&parameters, ctx.seed)?;
        let stepping = timestep::choose(&scene, &parameters.solver, parameters.ut.grip_speed_m_s);
        // The UT protocol with its grips and its initial stretch field reversed.
        let mut protocol = ut::protocol(&parameters, &scene, &stepping, None);
        for GroupMotion { velocity_m_s, .. } in &mut protocol.motions {
            velocity_m_s[0] = -velocity_m_s[0];
        }
        if let Some(InitialStretch { rate_1_s, .. }) = &mut protocol.initial_stretch {
            rate_1_s[0] = -rate_1_s[0];
        }
        protocol.label = self.name().into();
        let centre = |group: &str| {
            let members = &scene.groups[group];
            members.iter().map(|&i| scene.particles[i as usize].position_m[0]).sum::<f64>() / members.len() as f64
        };
        let mut gauge = Gauge {
            area_m2: parameters.ut.width_mm * 1e-3 * native_dem::dim::THICKNESS_M,
            gauge_m: centre(ut::GAUGE_RIGHT) - centre(ut::GAUGE_LEFT),
            rows: Vec::new(),
        };
        let run = engine.run(&scene, &protocol, &mut gauge)?;
        let curve = Curve { headers: vec!["comp_strain".into(), "comp_stress_mpa".into()], rows: gauge.rows };
        let modulus = secant_modulus(&curve, MODULUS_STRAIN);
        Ok(TestOutcome {
            test: "uc",
            properties: BTreeMap::from([("compressive_modulus_mpa".to_string(), modulus)]),
            labels: BTreeMap::new(),
            curve,
            quasi_static: QuasiStatic::default(),
            stepping,
            particles: scene.particles.len(),
            bonds: scene.bonds.len(),
            run,
            plot: PlotSpec {
                title: "Uniaxial compression".into(),
                file: "stress_strain.svg".into(),
                x_label: "compressive strain (-)".into(),
                y_label: "compressive stress (MPa)".into(),
                series: vec![PlotSeries {
                    label: "engineering".into(),
                    x: "comp_strain".into(),
                    y: "comp_stress_mpa".into(),
                }],
            },
        })
    }
}

/// Stress over strain at the first sample past `strain` (MPa).
fn secant_modulus(curve: &Curve, strain: f64) -> Option<f64> {
    curve.rows.iter().find(|r| r[0] >= strain).map(|r| r[1] / r[0])
}

#[test]
fn a_test_written_in_one_file_runs_on_the_engine_unchanged_and_compresses_like_it_stretches() {
    let parameters = common::parameters(&["length_mm=8", "width_mm=3", "gauge_length_mm=4"]);
    let options = EngineOptions { threads: None, workdir: None, mpi_ranks: None };
    let mut engine = engine::create("native", &options).unwrap();
    let (mut on_frame, on_progress) = (|_: &engine::Frame| Ok(()), |_| {});
    let effects = EffectSet::none();
    let mut ctx = TestContext {
        parameters: &parameters,
        seed: 3,
        effects: &effects,
        frames: None,
        on_frame: &mut on_frame,
        on_progress: &on_progress,
    };
    let compression = UniaxialCompression.run(engine.as_mut(), &mut ctx).expect("the toy test runs");
    let compressive = compression.properties["compressive_modulus_mpa"].expect("reached 1 % compression");

    // The same bar pulled by the library's UT, its secant read the same way.
    let tension = common::run("ut", &parameters, 3);
    let curve = &tension.curve;
    let (strain, stress) = (curve.column("eng_strain").unwrap(), curve.column("eng_stress_mpa").unwrap());
    let k = strain.iter().position(|&e| e >= MODULUS_STRAIN).expect("reached 1 % tension");
    let tensile = stress[k] / strain[k];
    assert!(compressive > 0.0 && tensile > 0.0);
    let gap = compressive / tensile - 1.0;
    assert!(
        gap.abs() < 0.05,
        "compressive {compressive:.4} MPa against tensile {tensile:.4} MPa: {:+.1} %",
        100.0 * gap
    );
}
