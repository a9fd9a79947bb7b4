//! What `gepdem reproduce` runs: the paper's calibration as eleven stages of
//! gepdem commands, for a quick or a full budget. Pure data: the runner
//! executes it, the report reads what it wrote.
//!
//! Every path in a stage is relative to the output folder, and every command
//! runs with the output folder as its working directory, so that a finished
//! folder can be moved and still resumes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::paper;

/// What the user asked for; a rerun in the same folder must ask for the same.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub quick: bool,
    pub engine: String,
    /// Absolute path of the user's experiments folder, if any.
    pub experiments: Option<PathBuf>,
    /// Absolute path of the base model (`--params`): the adhesive's density,
    /// adherends, thickness and geometry; every run starts from it.
    #[serde(default)]
    pub params: Option<PathBuf>,
    /// Absolute path of the user's campaign boxes (`--design-file`), in the
    /// shape of data/designs.toml; its `[bulk]` and `[interlaminar]` replace the built-in ones.
    #[serde(default)]
    pub design_file: Option<PathBuf>,
}

/// Sizes of the campaigns, regressions, specimens and studies.
#[derive(Clone, Debug)]
pub struct Budget {
    pub label: &'static str,
    pub bulk_samples: usize,
    pub interlaminar_samples: usize,
    pub gep_preset: &'static str,
    pub gep_generations: usize,
    /// Overrides every run starts from (coarser packings in the quick budget).
    pub model: Vec<String>,
    /// Minimum-radius range of the bulk campaign, mm (Table 2: 0.05–0.2).
    pub bulk_rmin_range_mm: (f64, f64),
    /// Joint geometry of the validation runs and the gap diagnosis.
    pub joints: Vec<String>,
    /// Extra overrides of the PPA joints, whose brittle interface the automatic density scaling leaves at 1.
    pub brittle_joints: Vec<String>,
    /// SLJ overrides of the thickness study's joints.
    pub thickness_slj: Vec<String>,
    pub fracture_thicknesses_mm: Vec<f64>,
    pub slj_thicknesses_mm: Vec<f64>,
    pub slj_moduli_gpa: Vec<f64>,
    /// The effect the default diagnosis withholds from its synthetic experiments, and why that one.
    pub withheld_effect: &'static str,
    pub withheld_because: &'static str,
    /// Overrides of the calibrated model that the diagnosis (twin and model) runs on.
    pub diagnosis_model: Vec<String>,
    pub twin_tests: &'static str,
    /// Of the twin's tests: where the diagnosis looks for the gap (not calibrated on).
    pub twin_validation: &'static str,
    pub twin_held_out: &'static str,
    pub twin_specimens: usize,
    pub diagnosis_seeds: &'static str,
}

fn strings(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

impl Budget {
    /// About two minutes on two cores: coarse packings (r_min 0.2 mm, three
    /// layers through the bond line), a faster quasi-static loading, short
    /// joints and small campaigns. Labelled as such in the report.
    pub fn quick() -> Budget {
        Budget {
            label: "quick (coarse packings, small campaigns, short joints; not the paper's resolution)",
            bulk_samples: 40,
            interlaminar_samples: 40,
            gep_preset: "thorough",
            gep_generations: 100,
            model: strings(&["material.rmin_mm=0.2", "solver.quasi_static_mach=0.05", "joint.min_layers=3"]),
            bulk_rmin_range_mm: (0.15, 0.3),
            joints: strings(&[
                "slj.slj_free_length_mm=20",
                "slj.slj_adherend_rows=3",
                "dcb.dcb_length_mm=50",
                "dcb.dcb_crack_length_mm=15",
                "dcb.dcb_adherend_rows=4",
                "dcb.dcb_max_opening_mm=6",
                "enf.enf_half_span_mm=30",
                "enf.enf_crack_length_mm=15",
                "enf.enf_adherend_rows=4",
                "enf.enf_max_deflection_mm=5.5",
            ]),
            // Measured on the quick PPA–PPA joint: peak load +9 %, kinetic/strain energy before the peak 0.02, 5× faster.
            brittle_joints: strings(&["solver.density_scale=10"]),
            thickness_slj: strings(&[
                "slj.slj_free_length_mm=20",
                "slj.slj_adherend_rows=3",
                "slj.slj_stop_fraction_of_peak=0.8",
            ]),
            fracture_thicknesses_mm: vec![0.1, 0.4, 0.7, 1.0],
            slj_thicknesses_mm: vec![0.3, 0.9],
            slj_moduli_gpa: vec![70.0, 10.0, 200.0],
            withheld_effect: "interface_degradation=0.6",
            withheld_because: "a weaker adhesion than the calibration assumed, one reading of the paper's \
                               PPA–PPA joints failing earlier than modelled; the quick test set (UT, the \
                               interlaminar models and a lap joint) can see it, where the ENF that shows compression stiffening is \
                               too slow for a quick run",
            diagnosis_model: Vec::new(),
            twin_tests: "ut,normal,shear,slj",
            twin_validation: "shear",
            twin_held_out: "slj",
            twin_specimens: 3,
            diagnosis_seeds: "1,2",
        }
    }

    /// The paper's resolution (Table 4 packings, five layers through the
    /// bond line) for the campaigns, calibrations and validation runs, its
    /// campaign sizes (300 bulk and 100 interlaminar samples), the
    /// DCB and ENF shortened to where their peaks lie, shorter free adherends
    /// in the thickness study's joints, and the diagnosis on a coarser
    /// packing of the calibrated model, so that the whole run fits in
    /// twenty minutes on two cores.
    pub fn full() -> Budget {
        Budget {
            label: "full (paper resolution and campaign sizes; the diagnosis on a coarser packing)",
            bulk_samples: 300,
            interlaminar_samples: 100,
            gep_preset: "thorough",
            gep_generations: 400,
            model: Vec::new(),
            bulk_rmin_range_mm: (0.05, 0.2),
            joints: strings(&[
                "dcb.dcb_length_mm=60",
                "dcb.dcb_crack_length_mm=20",
                "dcb.dcb_max_opening_mm=12",
                "enf.enf_half_span_mm=30",
                "enf.enf_crack_length_mm=15",
                "enf.enf_max_deflection_mm=8",
            ]),
            brittle_joints: Vec::new(),
            // The study reads the peak load (and where the bonds broke), so its
            // joints stop once the load has fallen to 80 % of the peak, not 20 %.
            thickness_slj: strings(&["slj.slj_free_length_mm=20", "slj.slj_stop_fraction_of_peak=0.8"]),
            fracture_thicknesses_mm: paper::FRACTURE_THICKNESSES_MM.to_vec(),
            slj_thicknesses_mm: vec![0.1, 0.5, 0.9, 1.4],
            slj_moduli_gpa: vec![70.0, 10.0, 200.0],
            withheld_effect: "compression_stiffening=8",
            withheld_because: "the paper's own explanation of its ENF gap (§4.3): a soft bond cannot be stiffer \
                               in compression, so the adhesive squeezes under the load nose",
            // data/diagnosis_quick.toml's coarse model: every joint runs in 5–40 s.
            diagnosis_model: strings(&[
                "material.rmin_mm=0.15",
                "joint.min_layers=3",
                "slj.slj_free_length_mm=20",
                "slj.slj_adherend_rows=3",
                "dcb.dcb_adherend_rows=4",
                "enf.enf_half_span_mm=30",
                "enf.enf_crack_length_mm=15",
                "enf.enf_adherend_rows=4",
                "enf.enf_max_deflection_mm=8",
            ]),
            // The case study's set (docs/diagnosis.md): the DCB is the calibration
            // test that sees κ. With the normal model in its place the calibrated
            // model's UT, normal and SLJ barely respond to κ, the fit stays at
            // neutral and the verdict is `none` (measured on a full run).
            twin_tests: "ut,dcb,slj,enf",
            twin_validation: "dcb,slj",
            twin_held_out: "enf",
            twin_specimens: 3,
            diagnosis_seeds: "1,2",
        }
    }

    pub fn of(settings: &Settings) -> Budget {
        if settings.quick {
            Budget::quick()
        } else {
            Budget::full()
        }
    }
}

/// One `gepdem` command line, without the program name.
#[derive(Clone, Debug, PartialEq)]
pub struct Invocation {
    pub args: Vec<String>,
    /// Appended when this path already exists: how a command resumes its own partial work.
    pub resume: Option<(PathBuf, String)>,
}

impl Invocation {
    pub fn new(args: Vec<String>) -> Invocation {
        Invocation { args, resume: None }
    }
    fn resuming(mut self, when_exists: &str, flag: &str) -> Invocation {
        self.resume = Some((PathBuf::from(when_exists), flag.into()));
        self
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    Run(Invocation),
    /// Independent runs, as many at once as there are jobs.
    Parallel(Vec<Invocation>),
    /// Try each in turn until one succeeds; if none does and the last wrote
    /// `output`, keep it and record the miss (a calibration that missed its
    /// tolerance is still the best the models could do, and the report says so).
    FirstOf {
        alternatives: Vec<(Invocation, String)>,
        output: PathBuf,
    },
    Write {
        path: PathBuf,
        text: String,
    },
    /// A targets file from the properties of a finished run's result.json.
    TargetsFromRun {
        result: PathBuf,
        properties: Vec<String>,
        comment: String,
        path: PathBuf,
    },
    /// A file copied as it is (a stage with nothing to fit passes its input on).
    Copy {
        from: PathBuf,
        to: PathBuf,
    },
    /// A campaign box derived from a finished run of the base model and the
    /// lab's targets ([`derived_design`]).
    DesignFromRun {
        result: PathBuf,
        design: &'static str,
        targets: Vec<(String, f64)>,
        rmin_range_mm: (f64, f64),
        path: PathBuf,
    },
    Report,
}

#[derive(Clone, Debug)]
pub struct Stage {
    pub folder: &'static str,
    pub title: &'static str,
    pub steps: Vec<Step>,
    /// Files a finished stage must have; a stage marked done without them is corrupt.
    pub outputs: Vec<PathBuf>,
    /// Rough wall time on two cores, for the ETA (s).
    pub nominal_s: f64,
    /// It reads nothing the stage before it writes, so it runs at the same
    /// time: the runs of either fill the cores the other's last runs leave idle.
    pub beside_previous: bool,
}

/// The index past the last stage that runs beside stage `i`.
pub fn group_end(stages: &[Stage], i: usize) -> usize {
    let mut end = (i + 1).min(stages.len());
    while end < stages.len() && stages[end].beside_previous {
        end += 1;
    }
    end
}

pub const BULK_PROPERTIES: [&str; 3] = ["tensile_strength_mpa", "peak_strain", "secant_modulus_mpa"];
pub const FRACTURE_PROPERTIES: [&str; 2] = ["mode_i_fracture_energy_n_per_mm", "mode_ii_fracture_energy_n_per_mm"];

/// The validation runs of stage 8: (folder, test, extra overrides, label).
pub const VALIDATION_RUNS: [(&str, &str, &str, &str); 6] = [
    ("ut", "ut", "", "UT (Fig. 9)"),
    ("dcb", "dcb", "", "DCB, AL–AL (Fig. 14a)"),
    ("enf", "enf", "", "ENF, AL–AL (Fig. 14b)"),
    ("slj_al_al", "slj", "", "SLJ, AL–AL (Fig. 15)"),
    ("slj_al_ppa", "slj", "joint.adherend_top=ppa", "SLJ, AL–PPA (Fig. 17a)"),
    ("slj_ppa_ppa", "slj", "joint.adherend=ppa", "SLJ, PPA–PPA (Fig. 17b)"),
];

pub const BULK_CAMPAIGN: &str = "01_bulk_campaign";
pub const BULK_MODELS: &str = "02_bulk_models";
pub const SENSITIVITY: &str = "03_sensitivity";
pub const BULK_CALIBRATION: &str = "04_bulk_calibration";
pub const INTERLAMINAR_CAMPAIGN: &str = "05_interlaminar_campaign";
pub const INTERLAMINAR_MODELS: &str = "06_interlaminar_models";
pub const INTERLAMINAR_CALIBRATION: &str = "07_interlaminar_calibration";
pub const VALIDATION: &str = "08_validation";
pub const THICKNESS: &str = "09_thickness_study";
pub const DIAGNOSIS: &str = "10_gap_diagnosis";
pub const REPORT: &str = "11_report";

/// Where the user's targets come from, worked out before any run.
#[derive(Clone, Debug, Default)]
pub struct UserTargets {
    /// Bulk properties from the experiments' UT curves, if there are any.
    pub bulk: Option<Vec<(String, f64)>>,
    /// Fracture energies (N/mm) from the experiments' traction–separation curves.
    pub fracture: Vec<(String, f64)>,
    /// The designs (`bulk`, `interlaminar`) the user's `--design-file` holds.
    pub designs_in_file: Vec<String>,
    /// The nominal strain rate (1/s) of the tests calibrated on, recorded in
    /// every model the calibration writes.
    pub calibration_strain_rate_per_s: Option<f64>,
}

fn path(parts: &[&str]) -> String {
    parts.iter().collect::<PathBuf>().to_string_lossy().into_owned()
}

fn with_overrides(mut args: Vec<String>, overrides: &[String]) -> Vec<String> {
    for o in overrides {
        args.push("--set".into());
        args.push(o.clone());
    }
    args
}

fn targets_toml(comment: &str, test: Option<&str>, targets: &[(String, f64)]) -> String {
    let mut s = format!("# {comment}\n");
    if let Some(t) = test {
        s.push_str(&format!("test = \"{t}\"\n"));
    }
    s.push_str("[targets]\n");
    for (k, v) in targets {
        s.push_str(&format!("{k} = {v}\n"));
    }
    s
}

fn regress(data: &str, target: &str, budget: &Budget, out: &str) -> Invocation {
    Invocation::new(strings(&[
        "regress",
        "--data",
        data,
        "--target",
        target,
        "--preset",
        budget.gep_preset,
        "--generations",
        &budget.gep_generations.to_string(),
        "--out",
        &path(&[out, target]),
    ]))
}

fn bulk_design(budget: &Budget) -> String {
    design_text("bulk", budget.bulk_rmin_range_mm, (1.0, 1.0), "The paper's Table 2 ranges")
}

/// A design of the built-in shape with E_m's range scaled by `scales.0` and
/// f_r's by `scales.1`.
fn design_text(design: &str, (lo, hi): (f64, f64), (em, fr): (f64, f64), what: &str) -> String {
    let range = |key: &str, min: f64, max: f64| format!("{{ key = \"{key}\", min = {min:?}, max = {max:?} }},\n");
    if design == "interlaminar" {
        return format!(
            "# {what}.\n[interlaminar]\ndescription = \"{what}\"\ntest = \"interlaminar\"\nparameters = [\n{}{}{}]\n",
            range("sb_kratio", 1.0, 10.0),
            range("beta", 0.2, 3.0),
            range("sb_ref_str_mpa", 0.5 * fr, 3.0 * fr)
        );
    }
    format!(
        "# {what}, with r_min over {lo}–{hi} mm.\n[bulk]\ndescription = \"{what}, r_min {lo}–{hi} mm\"\ntest = \"ut\"\n\
         parameters = [\n{}{}{}{}{}{}{}]\n",
        range("sb_emod_mpa", em, 6.0 * em),
        range("sb_kratio", 1.0, 10.0),
        range("sb_rmul", 0.2, 2.0),
        range("sb_ref_str_mpa", fr, 10.0 * fr),
        range("rmin_mm", lo, hi),
        range("alpha_a", 1.0, 1.5),
        range("beta", 0.1, 1.0),
    )
}

/// A campaign box around another adhesive's lab properties. The soft-bond law
/// and the contacts are linear in stress: scaling E_m and f_r by s scales
/// every stress of a run by s and leaves its strains alone. The Sobol indices
/// name the parameter that carries each property (E_s: E_m; f_t: f_r), so the
/// paper's box is moved by E_m × E_s,lab/E_s,base and f_r × f_t,lab/f_t,base,
/// where the base is the base model's own UT. ε_p, which follows f_r/E_m,
/// moves with the ratio of the two. `base` and `targets` hold bulk property
/// values by name.
pub fn derived_design(
    design: &str,
    rmin_range_mm: (f64, f64),
    base: &dyn Fn(&str) -> Option<f64>,
    targets: &[(String, f64)],
) -> Result<String, String> {
    let target = |k: &str| targets.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
    let ratio = |k: &str| -> Result<(f64, f64, f64), String> {
        let (t, b) =
            (target(k).ok_or(format!("no lab target `{k}`"))?, base(k).ok_or(format!("the base run has no `{k}`"))?);
        if !(t > 0.0 && b > 0.0) {
            return Err(format!("`{k}`: lab {t}, base model {b}: both must be positive to scale the box"));
        }
        Ok((t / b, t, b))
    };
    let (em, es_lab, es_base) = ratio(BULK_PROPERTIES[2])?;
    // Without a measured f_t (no specimen failed), f_r follows E_m: the same stress scale.
    let (fr, strength) = match target(BULK_PROPERTIES[0]) {
        Some(_) => {
            let (fr, ft_lab, ft_base) = ratio(BULK_PROPERTIES[0])?;
            (fr, format!("f_t {ft_lab:.4} against {ft_base:.4} MPa"))
        }
        None => (em, "no f_t was measured, so by the same factor as E_m".to_string()),
    };
    let what = format!(
        "Derived from the lab: the paper's box with E_m scaled by {em:.4} (E_s {es_lab:.4} MPa in the lab, \
         {es_base:.4} MPa for the base model) and f_r by {fr:.4} ({strength})"
    );
    Ok(design_text(design, rmin_range_mm, (em, fr), &what))
}

fn list(values: &[f64]) -> String {
    values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",")
}

/// The eleven stages for these settings.
pub fn stages(settings: &Settings, targets: &UserTargets) -> Vec<Stage> {
    let plan = Plan::new(settings, targets);
    vec![
        plan.bulk_campaign(),
        plan.bulk_models(),
        plan.sensitivity(),
        plan.bulk_calibration(),
        plan.interlaminar_campaign(),
        plan.interlaminar_models(),
        plan.interlaminar_calibration(),
        plan.validation(),
        plan.thickness(),
        plan.diagnosis(),
        report_stage(),
    ]
}

/// The bulk calibration's parameter file, which the interlaminar stages start from.
fn bulk_params() -> String {
    path(&[BULK_CALIBRATION, "calibration", "params.toml"])
}

/// The calibrated model every later stage runs.
fn calibrated() -> String {
    path(&[INTERLAMINAR_CALIBRATION, "calibration", "params.toml"])
}

/// The base model's own UT (a run in the bulk campaign's folder): with lab
/// targets and no box of the user's, the campaign boxes are derived from it.
fn base_ut() -> String {
    path(&[BULK_CAMPAIGN, "base_ut"])
}

/// What every stage is built from.
struct Plan<'a> {
    settings: &'a Settings,
    targets: &'a UserTargets,
    budget: Budget,
    /// Every run that does not start from a calibrated file starts from the base model.
    base: Vec<String>,
}

impl<'a> Plan<'a> {
    fn new(settings: &'a Settings, targets: &'a UserTargets) -> Plan<'a> {
        let mut budget = Budget::of(settings);
        if let Some(rate) = targets.calibration_strain_rate_per_s {
            budget.model.push(format!("material.calibration_rate_per_s={rate}"));
        }
        let base = match &settings.params {
            Some(p) => vec!["--params".into(), p.to_string_lossy().into_owned()],
            None => Vec::new(),
        };
        Plan { settings, targets, budget, base }
    }

    fn campaign(&self, design: &str, samples: usize, folder: &str, extra: Vec<String>) -> Invocation {
        let out = path(&[folder, "campaign"]);
        let mut args = strings(&["campaign", "--design", design, "--samples", &samples.to_string()]);
        args.extend(strings(&["--seed", "2026", "--engine", &self.settings.engine, "--out", &out]));
        args.extend(extra);
        Invocation::new(args).resuming(&path(&[folder, "campaign", "campaign.json"]), "--resume")
    }

    /// The user's design file, if it holds the box `name`.
    fn user_design(&self, name: &str) -> Option<&PathBuf> {
        self.settings.design_file.as_ref().filter(|_| self.targets.designs_in_file.iter().any(|d| d == name))
    }

    /// The lab's bulk targets, when the boxes are to be derived from them.
    fn derive_from(&self) -> Option<&Vec<(String, f64)>> {
        self.targets.bulk.as_ref().filter(|_| self.settings.experiments.is_some())
    }

    fn calibrate(&self, targets_file: &str, models: &str, out: &str, start: Option<&str>) -> Invocation {
        let mut args = strings(&["calibrate", "--targets", targets_file, "--models", models, "--verify"]);
        args.extend(strings(&["--engine", &self.settings.engine, "--out", out]));
        match start {
            Some(b) => args.extend(strings(&["--params", b])),
            None => args.extend(self.base.iter().cloned()),
        }
        Invocation::new(with_overrides(args, &self.budget.model))
    }

    /// The Latin-hypercube UT campaign over the bulk box (the user's, the lab-derived or the paper's).
    fn bulk_campaign(&self) -> Stage {
        let settings = self.settings;
        let budget = &self.budget;
        let engine = self.settings.engine.as_str();
        let base = &self.base;
        let base_ut = base_ut();
        let derive_from = self.derive_from();
        let design_file = path(&[BULK_CAMPAIGN, "designs.toml"]);
        let mut bulk_steps = Vec::new();
        let bulk_design_file = match (self.user_design("bulk"), derive_from) {
            (Some(file), _) => file.to_string_lossy().into_owned(),
            (None, Some(lab)) => {
                let mut args = strings(&["simulate", "--test", "ut", "--engine", engine, "--out", &base_ut]);
                args.extend(base.iter().cloned());
                bulk_steps.push(Step::Run(Invocation::new(with_overrides(args, &budget.model))));
                bulk_steps.push(Step::DesignFromRun {
                    result: path(&[&base_ut, "result.json"]).into(),
                    design: "bulk",
                    targets: lab.clone(),
                    rmin_range_mm: budget.bulk_rmin_range_mm,
                    path: design_file.clone().into(),
                });
                design_file.clone()
            }
            (None, None) => {
                bulk_steps.push(Step::Write { path: design_file.clone().into(), text: bulk_design(&budget) });
                design_file.clone()
            }
        };
        let mut campaign_args = strings(&["--design-file", &bulk_design_file]);
        campaign_args.extend(base.iter().cloned());
        bulk_steps.push(Step::Run(self.campaign(
            "bulk",
            budget.bulk_samples,
            BULK_CAMPAIGN,
            with_overrides(campaign_args, &budget.model),
        )));
        Stage {
            folder: BULK_CAMPAIGN,
            title: "bulk campaign (UT, Latin hypercube over the bulk box)",
            steps: bulk_steps,
            outputs: vec![path(&[BULK_CAMPAIGN, "campaign", "dataset.csv"]).into()],
            nominal_s: if settings.quick { 8.0 } else { 520.0 },
            beside_previous: false,
        }
    }

    /// GEP models of the three bulk properties, from that campaign.
    fn bulk_models(&self) -> Stage {
        self.gep_models(BULK_MODELS, "GEP models of f_t, ε_p and E_s", BULK_CAMPAIGN, &BULK_PROPERTIES, (8.0, 25.0))
    }

    /// One GEP model per property of `campaign`'s data set, in parallel;
    /// `nominal_s` is the (quick, full) budget.
    fn gep_models(
        &self,
        folder: &'static str,
        title: &'static str,
        campaign: &str,
        properties: &[&str],
        nominal_s: (f64, f64),
    ) -> Stage {
        let data = path(&[campaign, "campaign", "dataset.csv"]);
        Stage {
            folder,
            title,
            steps: vec![Step::Parallel(properties.iter().map(|t| regress(&data, t, &self.budget, folder)).collect())],
            outputs: properties.iter().map(|t| path(&[folder, t, "model.json"]).into()).collect(),
            nominal_s: if self.settings.quick { nominal_s.0 } else { nominal_s.1 },
            beside_previous: false,
        }
    }

    /// The Fig. 8 sweeps and Sobol indices of the bulk models.
    fn sensitivity(&self) -> Stage {
        Stage {
            folder: SENSITIVITY,
            title: "sensitivity (Fig. 8 sweeps, Sobol indices)",
            steps: vec![Step::Run(Invocation::new(strings(&[
                "sensitivity",
                "--models",
                BULK_MODELS,
                "--out",
                &path(&[SENSITIVITY, "sensitivity"]),
            ])))],
            outputs: vec![path(&[SENSITIVITY, "sensitivity", "sensitivity.json"]).into()],
            nominal_s: 3.0,
            beside_previous: false,
        }
    }

    /// The bulk calibration to the lab's UT, or to what Table 4 produces, verified by the DE model.
    fn bulk_calibration(&self) -> Stage {
        let settings = self.settings;
        let targets = self.targets;
        let budget = &self.budget;
        let engine = self.settings.engine.as_str();
        let base = &self.base;
        let bulk_params = bulk_params();
        let bulk_targets_file = path(&[BULK_CALIBRATION, "targets.toml"]);
        let table4_run = path(&[BULK_CALIBRATION, "table4_ut"]);
        let mut bulk_steps = Vec::new();
        match &targets.bulk {
            Some(t) => bulk_steps.push(Step::Write {
                path: bulk_targets_file.clone().into(),
                text: targets_toml("bulk targets from the experiments' UT curves", None, t),
            }),
            None => {
                let mut args = strings(&["simulate", "--test", "ut", "--engine", engine, "--out", &table4_run]);
                args.extend(base.iter().cloned());
                args = with_overrides(args, &budget.model);
                bulk_steps.push(Step::Run(Invocation::new(args)));
                bulk_steps.push(Step::TargetsFromRun {
                    result: path(&[&table4_run, "result.json"]).into(),
                    properties: strings(&BULK_PROPERTIES),
                    comment: "bulk targets: what the paper's calibrated Table 4 set produces in this model \
                              (the paper's UT data are confidential)"
                        .into(),
                    path: bulk_targets_file.clone().into(),
                });
            }
        }
        let bulk_out = path(&[BULK_CALIBRATION, "calibration"]);
        bulk_steps.push(Step::FirstOf {
            alternatives: vec![(
                self.calibrate(&bulk_targets_file, BULK_MODELS, &bulk_out, None),
                "f_t, ε_p and E_s together".into(),
            )],
            output: bulk_params.clone().into(),
        });
        Stage {
            folder: BULK_CALIBRATION,
            title: "bulk calibration (verified by the DE model)",
            steps: bulk_steps,
            outputs: vec![bulk_params.clone().into(), path(&[&bulk_out, "calibration.json"]).into()],
            nominal_s: if settings.quick { 6.0 } else { 45.0 },
            // The sensitivity analysis reads the bulk models; so does this, and nothing of the sensitivity's.
            beside_previous: true,
        }
    }

    /// The interlaminar campaign, E_m and m fixed at the bulk calibration.
    fn interlaminar_campaign(&self) -> Stage {
        let settings = self.settings;
        let budget = &self.budget;
        let bulk_params = bulk_params();
        let base_ut = base_ut();
        let derive_from = self.derive_from();
        let mut inter_campaign_args = strings(&["--params", &bulk_params]);
        let mut inter_campaign_steps = Vec::new();
        match (self.user_design("interlaminar"), derive_from) {
            (Some(file), _) => inter_campaign_args.extend(strings(&["--design-file", &file.to_string_lossy()])),
            (None, Some(lab)) => {
                let derived = path(&[INTERLAMINAR_CAMPAIGN, "designs.toml"]);
                inter_campaign_steps.push(Step::DesignFromRun {
                    result: path(&[&base_ut, "result.json"]).into(),
                    design: "interlaminar",
                    targets: lab.clone(),
                    rmin_range_mm: budget.bulk_rmin_range_mm,
                    path: derived.clone().into(),
                });
                inter_campaign_args.extend(strings(&["--design-file", &derived]));
            }
            (None, None) => {}
        }
        inter_campaign_steps.push(Step::Run(self.campaign(
            "interlaminar",
            budget.interlaminar_samples,
            INTERLAMINAR_CAMPAIGN,
            with_overrides(inter_campaign_args, &budget.model),
        )));
        Stage {
            folder: INTERLAMINAR_CAMPAIGN,
            title: "interlaminar campaign (K, f_r, β; E_m and m from the bulk calibration)",
            steps: inter_campaign_steps,
            outputs: vec![path(&[INTERLAMINAR_CAMPAIGN, "campaign", "dataset.csv"]).into()],
            nominal_s: if settings.quick { 8.0 } else { 60.0 },
            beside_previous: false,
        }
    }

    /// GEP models of the two fracture energies.
    fn interlaminar_models(&self) -> Stage {
        self.gep_models(
            INTERLAMINAR_MODELS,
            "GEP models of G_IC and G_IIC",
            INTERLAMINAR_CAMPAIGN,
            &FRACTURE_PROPERTIES,
            (6.0, 20.0),
        )
    }

    /// The fracture-energy calibration (both energies, else mode I alone), verified by the DE model.
    fn interlaminar_calibration(&self) -> Stage {
        let settings = self.settings;
        let targets = self.targets;
        let bulk_params = bulk_params();
        let calibrated = calibrated();
        let fracture_targets: Vec<(String, f64)> = if targets.fracture.is_empty() {
            vec![
                (FRACTURE_PROPERTIES[0].into(), paper::TABLE5_AL_MODE_I_N_PER_MM),
                (FRACTURE_PROPERTIES[1].into(), paper::TABLE5_AL_MODE_II_N_PER_MM),
            ]
        } else {
            targets.fracture.clone()
        };
        let source = if targets.fracture.is_empty() {
            "Table 5, AL–AL (measured)"
        } else {
            "the experiments' traction–separation curves"
        };
        let both = path(&[INTERLAMINAR_CALIBRATION, "targets.toml"]);
        let mut inter_steps = vec![Step::Write {
            path: both.clone().into(),
            text: targets_toml(&format!("fracture-energy targets: {source}"), Some("interlaminar"), &fracture_targets),
        }];
        let inter_out = path(&[INTERLAMINAR_CALIBRATION, "calibration"]);
        let mut alternatives = vec![(
            self.calibrate(&both, INTERLAMINAR_MODELS, &inter_out, Some(&bulk_params)),
            "G_IC and G_IIC together".into(),
        )];
        if fracture_targets.len() > 1 {
            // The models may not reach both at once (they did not with the paper's
            // ranges: docs/interlaminar.md); mode I, the DCB's, is then kept.
            let mode_i = path(&[INTERLAMINAR_CALIBRATION, "targets_mode_i.toml"]);
            inter_steps.push(Step::Write {
                path: mode_i.clone().into(),
                text: targets_toml(&format!("G_IC alone: {source}"), Some("interlaminar"), &fracture_targets[..1]),
            });
            alternatives.push((
                self.calibrate(&mode_i, INTERLAMINAR_MODELS, &inter_out, Some(&bulk_params)),
                "G_IC alone".into(),
            ));
        }
        inter_steps.push(Step::FirstOf { alternatives, output: calibrated.clone().into() });
        let mut inter_outputs = vec![calibrated.clone().into(), path(&[&inter_out, "calibration.json"]).into()];
        // Lab curves with no fracture test to calibrate on: the bulk calibration is the model.
        // Table 5 belongs to Teroson MS 9399, not to the user's adhesive.
        if settings.experiments.is_some() && targets.fracture.is_empty() {
            inter_steps = vec![Step::Copy { from: bulk_params.clone().into(), to: calibrated.clone().into() }];
            inter_outputs.truncate(1);
        }
        Stage {
            folder: INTERLAMINAR_CALIBRATION,
            title: "interlaminar calibration (verified by the DE model)",
            steps: inter_steps,
            outputs: inter_outputs,
            nominal_s: if settings.quick { 6.0 } else { 20.0 },
            beside_previous: false,
        }
    }

    /// The validation runs of the calibrated model.
    fn validation(&self) -> Stage {
        let settings = self.settings;
        let budget = &self.budget;
        let engine = self.settings.engine.as_str();
        let calibrated = calibrated();
        Stage {
            folder: VALIDATION,
            title: "validation runs: UT, DCB, ENF, SLJ AL–AL, AL–PPA, PPA–PPA",
            steps: vec![Step::Parallel(
                VALIDATION_RUNS
                    .iter()
                    .map(|(folder, test, extra, _)| {
                        let mut args = strings(&["simulate", "--test", test, "--engine", engine, "--threads", "1"]);
                        args.extend(strings(&["--params", &calibrated, "--out", &path(&[VALIDATION, folder])]));
                        let mut overrides = budget.joints.clone();
                        if !extra.is_empty() {
                            overrides.push(extra.to_string());
                        }
                        if extra.contains("ppa") {
                            overrides.extend(budget.brittle_joints.iter().cloned());
                        }
                        Invocation::new(with_overrides(args, &overrides))
                    })
                    .collect(),
            )],
            outputs: VALIDATION_RUNS.iter().map(|(f, ..)| path(&[VALIDATION, f, "result.json"]).into()).collect(),
            nominal_s: if settings.quick { 45.0 } else { 330.0 },
            beside_previous: false,
        }
    }

    /// The adhesive-thickness study.
    fn thickness(&self) -> Stage {
        let settings = self.settings;
        let budget = &self.budget;
        let engine = self.settings.engine.as_str();
        let calibrated = calibrated();
        let thickness_out = path(&[THICKNESS, "study"]);
        let mut thickness_args = strings(&["study", "thickness", "--engine", engine, "--params", &calibrated]);
        thickness_args.extend(strings(&[
            "--fracture-thicknesses-mm",
            &list(&budget.fracture_thicknesses_mm),
            "--slj-thicknesses-mm",
            &list(&budget.slj_thicknesses_mm),
            "--slj-moduli-gpa",
            &list(&budget.slj_moduli_gpa),
            "--out",
            &thickness_out,
        ]));
        Stage {
            folder: THICKNESS,
            title: "adhesive-thickness study (Figs. 18–19)",
            steps: vec![Step::Run(Invocation::new(with_overrides(thickness_args, &budget.thickness_slj)))],
            outputs: vec![
                path(&[&thickness_out, "thickness.json"]).into(),
                path(&[&thickness_out, "slj_thickness.json"]).into(),
            ],
            nominal_s: if settings.quick { 20.0 } else { 260.0 },
            beside_previous: true,
        }
    }

    /// The gap diagnosis, on the lab's curves or on a twin of the calibrated model.
    fn diagnosis(&self) -> Stage {
        let settings = self.settings;
        let budget = &self.budget;
        let engine = self.settings.engine.as_str();
        let calibrated = calibrated();
        let diagnosis_out = path(&[DIAGNOSIS, "diagnosis"]);
        let mut diagnosis_steps = Vec::new();
        let experiments = match &settings.experiments {
            Some(dir) => dir.to_string_lossy().into_owned(),
            None => {
                let twin = path(&[DIAGNOSIS, "experiments"]);
                let mut args = strings(&["twin", "--effects", budget.withheld_effect, "--tests", budget.twin_tests]);
                args.extend(strings(&["--validation", budget.twin_validation, "--held-out", budget.twin_held_out]));
                args.push("--specimens".into());
                args.extend(strings(&[&budget.twin_specimens.to_string(), "--noise", "0.01", "--seed", "5"]));
                args.extend(strings(&["--engine", engine, "--params", &calibrated, "--out", &twin]));
                let mut model = budget.joints.clone();
                model.extend(budget.diagnosis_model.iter().cloned());
                diagnosis_steps.push(Step::Run(Invocation::new(with_overrides(args, &model))));
                twin
            }
        };
        let model = match &settings.experiments {
            Some(_) => calibrated.clone(),
            None => path(&[&experiments, "model.toml"]),
        };
        let mut args = strings(&["diagnose", "--experiments", &experiments, "--model", &model, "--engine", engine]);
        args.extend(strings(&["--seeds", budget.diagnosis_seeds, "--out", &diagnosis_out]));
        diagnosis_steps.push(Step::Run(Invocation::new(args)));
        Stage {
            folder: DIAGNOSIS,
            title: "gap diagnosis",
            steps: diagnosis_steps,
            outputs: vec![path(&[&diagnosis_out, "diagnosis.json"]).into()],
            nominal_s: if settings.quick { 35.0 } else { 650.0 },
            beside_previous: true,
        }
    }
}

fn report_stage() -> Stage {
    Stage {
        folder: REPORT,
        title: "report",
        steps: vec![Step::Report],
        outputs: vec![PathBuf::from("report.html")],
        nominal_s: 1.0,
        beside_previous: false,
    }
}

/// The stage folder a relative output path belongs to.
pub fn stage_of(output: &Path) -> Option<String> {
    output.components().next().map(|c| c.as_os_str().to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args_of(stages: &[Stage], folder: &str) -> Vec<Vec<String>> {
        let stage = stages.iter().find(|s| s.folder == folder).unwrap();
        let mut all = Vec::new();
        for step in &stage.steps {
            match step {
                Step::Run(i) => all.push(i.args.clone()),
                Step::Parallel(v) => all.extend(v.iter().map(|i| i.args.clone())),
                Step::FirstOf { alternatives, .. } => all.extend(alternatives.iter().map(|(i, _)| i.args.clone())),
                _ => {}
            }
        }
        all
    }

    #[test]
    fn the_derived_box_scales_e_m_and_f_r_by_the_lab_over_the_base() {
        let base = |k: &str| match k {
            "tensile_strength_mpa" => Some(2.0),
            "secant_modulus_mpa" => Some(1.5),
            _ => None,
        };
        let lab = vec![
            ("tensile_strength_mpa".to_string(), 0.2),
            ("peak_strain".to_string(), 2.0),
            ("secant_modulus_mpa".to_string(), 0.3),
        ];
        let text = derived_design("bulk", (0.1, 0.2), &base, &lab).unwrap();
        let d = crate::campaign::design("bulk", Some(("derived", &text))).unwrap();
        let range = |k: &str| d.parameters.iter().find(|r| r.key == k).map(|r| (r.min, r.max)).unwrap();
        let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12;
        assert!(close(range("sb_emod_mpa"), (0.2, 1.2)), "{:?}", range("sb_emod_mpa"));
        assert!(close(range("sb_ref_str_mpa"), (0.1, 1.0)), "{:?}", range("sb_ref_str_mpa"));
        assert!(close(range("sb_kratio"), (1.0, 10.0)) && close(range("rmin_mm"), (0.1, 0.2)));
        assert!(d.description.contains("0.2000") && d.description.contains("0.1000"), "{}", d.description);
        let inter = derived_design("interlaminar", (0.1, 0.2), &base, &lab).unwrap();
        let d = crate::campaign::design("interlaminar", Some(("derived", &inter))).unwrap();
        assert!(d.parameters.iter().any(|r| r.key == "sb_ref_str_mpa" && (r.max - 0.3).abs() < 1e-12));
        // A lab property that is not positive cannot scale anything.
        let zero = vec![("tensile_strength_mpa".to_string(), 0.0), ("secant_modulus_mpa".to_string(), 0.3)];
        assert!(derived_design("bulk", (0.1, 0.2), &base, &zero).unwrap_err().contains("tensile_strength_mpa"));
    }

    #[test]
    fn the_base_model_and_the_users_boxes_reach_every_run_that_starts_from_defaults() {
        let settings = Settings {
            quick: true,
            engine: "native".into(),
            experiments: Some("/lab".into()),
            params: Some("/lab/base.toml".into()),
            design_file: Some("/lab/boxes.toml".into()),
        };
        let targets = UserTargets {
            bulk: Some(vec![("tensile_strength_mpa".into(), 1.0)]),
            fracture: Vec::new(),
            designs_in_file: vec!["interlaminar".into()],
            calibration_strain_rate_per_s: Some(0.01),
        };
        let planned = stages(&settings, &targets);
        let has = |args: &[String], flag: &str, value: &str| args.windows(2).any(|w| w[0] == flag && w[1] == value);
        // The bulk box is derived (the file has no [bulk]), from a base-model UT.
        let bulk = args_of(&planned, BULK_CAMPAIGN);
        assert!(bulk.iter().all(|a| has(a, "--params", "/lab/base.toml")), "{bulk:?}");
        assert!(bulk.iter().any(|a| a[0] == "simulate"));
        let campaign = bulk.iter().find(|a| a[0] == "campaign").unwrap();
        assert!(has(campaign, "--design-file", &path(&[BULK_CAMPAIGN, "designs.toml"])));
        let calibration = args_of(&planned, BULK_CALIBRATION);
        assert!(calibration.iter().all(|a| has(a, "--params", "/lab/base.toml")), "{calibration:?}");
        // The calibrated model records the rate it was calibrated at.
        assert!(calibration.iter().all(|a| has(a, "--set", "material.calibration_rate_per_s=0.01")));
        // The interlaminar box is the user's; that campaign starts from the bulk calibration.
        let inter = args_of(&planned, INTERLAMINAR_CAMPAIGN);
        assert!(has(&inter[0], "--design-file", "/lab/boxes.toml") && has(&inter[0], "--design", "interlaminar"));
        assert!(has(&inter[0], "--params", &path(&[BULK_CALIBRATION, "calibration", "params.toml"])));
        // Without any of it, the paper's defaults as before.
        let plain =
            stages(&Settings { quick: true, engine: "native".into(), ..Default::default() }, &UserTargets::default());
        assert!(args_of(&plain, BULK_CAMPAIGN).iter().all(|a| !a.iter().any(|x| x == "--params")));
    }
}
