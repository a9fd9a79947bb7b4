//! What a new virtual test takes: one file implementing `VirtualTest`, with
//! its own section of the parameter file registered beside it. This one,
//! uniaxial compression of the UT bar, lives outside the library and is
//! written against the public trait only; inside the library the same file
//! would go in `src/virtual_tests/` with one line in its `REGISTRY` to get a
//! `--test` name. No engine changes: an engine receives a scene and a
//! protocol, plain data, and never a test name. No loader changes: `[uc]`
//! takes `--set`, parameter files and range checks as every section does.
//!
//! It is also a physics check: the paper's soft bond is symmetric (κ = 1),
//! so the small-strain modulus in compression must match the one in tension.

mod common;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use gepdem::config::{self, Parameters, SectionConfig};
use gepdem::effects::EffectSet;
use gepdem::engine::{self, Control, Engine, EngineOptions, GroupMotion, InitialStretch, Observer, Sample};
use gepdem::scene::Scene;
use gepdem::timestep;
use gepdem::virtual_tests::{
    ut, Curve, PlotSeries, PlotSpec, QuasiStatic, TestContext, TestError, TestOutcome, VirtualTest,
};

/// The test's section of the parameter file, `[uc]`.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct UcConfig {
    /// The modulus is read as the secant up to this compressive strain.
    uc_modulus_strain: f64,
}

impl config::SectionConfig for UcConfig {
    const NAME: &'static str = "uc";
    const RANK: u32 = 100;
    const DEFAULTS_TOML: &'static str = "uc_modulus_strain = 0.01   # secant modulus read at this compressive strain\n";

    fn check(&self, rules: &config::Check) -> Result<(), config::ConfigError> {
        rules.within("uc.uc_modulus_strain", self.uc_modulus_strain, 1e-4, 0.1, "must be in [1e-4, 0.1]")
    }
}

gepdem::register_test_section!(UcConfig);

struct UniaxialCompression;

/// Engineering strain and stress of the gauge, compression positive.
struct Gauge {
    area_m2: f64,
    gauge_m: f64,
    stop_strain: f64,
    rows: Vec<Vec<f64>>,
}

impl Observer for Gauge {
    fn sample(&mut self, s: &Sample) -> Control {
        let (left, right) = (s.probe_force_n[0], s.probe_force_n[1]);
        let (gauge_l, gauge_r) = (s.probe_position_m[2], s.probe_position_m[3]);
        let compression_mpa = -0.5 * (left[0] - right[0]) / self.area_m2 * 1e-6;
        let strain = 1.0 - (gauge_r[0] - gauge_l[0]) / self.gauge_m;
        self.rows.push(vec![strain, compression_mpa]);
        if strain >= self.stop_strain {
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
        let modulus_strain = UcConfig::of(&parameters).uc_modulus_strain;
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
            stop_strain: 1.5 * modulus_strain,
            rows: Vec::new(),
        };
        let run = engine.run(&scene, &protocol, &mut gauge)?;
        let curve = Curve { headers: vec!["comp_strain".into(), "comp_stress_mpa".into()], rows: gauge.rows };
        let modulus = secant_modulus(&curve, modulus_strain);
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
    let parameters = common::parameters(&["length_mm=8", "width_mm=3", "gauge_length_mm=4", "uc_modulus_strain=0.01"]);
    let modulus_strain = UcConfig::of(&parameters).uc_modulus_strain;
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
    let k = strain.iter().position(|&e| e >= modulus_strain).expect("reached 1 % tension");
    let tensile = stress[k] / strain[k];
    assert!(compressive > 0.0 && tensile > 0.0);
    let gap = compressive / tensile - 1.0;
    assert!(
        gap.abs() < 0.05,
        "compressive {compressive:.4} MPa against tensile {tensile:.4} MPa: {:+.1} %",
        100.0 * gap
    );
}

#[test]
fn the_toy_tests_own_section_is_loaded_and_checked_like_every_other() {
    let defaults = config::defaults();
    assert_eq!(UcConfig::of(&defaults).uc_modulus_strain, 0.01);
    let set = |v: &str| config::load(None, &[v.to_string()]);
    let loaded = set("uc.uc_modulus_strain=0.02").expect("a value in range loads");
    assert_eq!(UcConfig::of(&loaded.parameters).uc_modulus_strain, 0.02);
    let printed = toml::to_string(&loaded.parameters).unwrap();
    assert!(printed.contains("[uc]\nuc_modulus_strain = 0.02"), "{printed}");
    for (arg, needle) in [
        ("uc_modulus_strain=0.5", "must be in [1e-4, 0.1]"),
        ("uc.uc_modulus_strain=soft", "uc.uc_modulus_strain"),
        ("uc.uc_strain=0.01", "known keys in [uc]: uc_modulus_strain"),
    ] {
        let message = set(arg).err().unwrap_or_else(|| panic!("--set {arg} was accepted")).to_string();
        assert!(message.contains(needle) && message.contains(&format!("--set {arg}")), "--set {arg}: {message}");
    }
}
