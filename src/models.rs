//! Symbolic models as `gepdem regress` saves them (DIR/model.json) and as
//! `sensitivity` and `calibrate` read them back: a directory holds one
//! model.json, or one sub-directory per target each holding one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::gep::expr::{export, Expr, Format};
use crate::gep::{Candidate, FitReport, Settings};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedModel {
    /// The target column (its name carries its unit).
    pub target: String,
    pub inputs: Vec<String>,
    /// Plain-text formula; `tree` is the same expression in machine form.
    pub expression: String,
    pub latex: String,
    pub complexity: usize,
    pub r2_train: f64,
    /// On the validation rows: neither trained on nor used to choose the model.
    pub r2_validation: f64,
    pub rmse_train: f64,
    pub rmse_validation: f64,
    /// On the selection rows, which chose the model off the Pareto front.
    #[serde(default)]
    pub r2_selection: f64,
    #[serde(default)]
    pub rmse_selection: f64,
    pub rows_train: usize,
    #[serde(default)]
    pub rows_selection: usize,
    pub rows_validation: usize,
    /// How the rows were divided, for a reader.
    #[serde(default)]
    pub split: String,
    pub tree: Expr,
    /// Input ranges seen in the data: where the model may be trusted.
    pub input_ranges: BTreeMap<String, (f64, f64)>,
    pub settings: Settings,
    pub search: SearchSummary,
    pub gepdem_version: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SearchSummary {
    pub runs: usize,
    pub generations: Vec<usize>,
    pub node_evaluations: u64,
    pub node_evaluations_per_second: f64,
    pub seconds: f64,
}

/// One row of pareto.csv.
pub fn front_csv(front: &[Candidate], inputs: &[String]) -> String {
    let mut s = String::from("complexity,rmse_train,r2_train,rmse_selection,r2_selection,expression\n");
    for c in front {
        s.push_str(&format!(
            "{},{:.9e},{:.6},{:.9e},{:.6},\"{}\"\n",
            c.complexity,
            c.rmse_train,
            c.r2_train,
            c.rmse_selection,
            c.r2_selection,
            c.expression.render(Format::Text, inputs)
        ));
    }
    s
}

impl SavedModel {
    /// The chosen model, scored on `validation`: rows that neither trained
    /// it nor chose it. `rows` counts the training and selection rows.
    #[allow(clippy::too_many_arguments)]
    pub fn from_report(
        target: &str,
        inputs: &[String],
        report: &FitReport,
        settings: &Settings,
        rows: (usize, usize),
        validation: &crate::gep::Data,
        split: String,
        input_ranges: BTreeMap<String, (f64, f64)>,
    ) -> SavedModel {
        let c = &report.chosen;
        let predicted = validation.predict(&c.expression);
        let rmse_validation =
            crate::gep::fitness::rmse(&predicted, &validation.y, crate::gep::fitness::Scaling::IDENTITY)
                .unwrap_or(f64::NAN);
        SavedModel {
            target: target.into(),
            inputs: inputs.to_vec(),
            expression: c.expression.render(Format::Text, inputs),
            latex: c.expression.render(Format::Latex, inputs),
            complexity: c.complexity,
            r2_train: c.r2_train,
            r2_validation: crate::gep::fitness::r_squared(&predicted, &validation.y),
            rmse_train: c.rmse_train,
            rmse_validation,
            r2_selection: c.r2_selection,
            rmse_selection: c.rmse_selection,
            rows_train: rows.0,
            rows_selection: rows.1,
            rows_validation: validation.rows(),
            split,
            tree: c.expression.clone(),
            input_ranges,
            settings: settings.clone(),
            search: SearchSummary {
                runs: settings.runs,
                generations: report.generations.clone(),
                node_evaluations: report.node_evaluations,
                node_evaluations_per_second: report.node_evaluations_per_second(),
                seconds: report.seconds,
            },
            gepdem_version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    /// The formula as a source file in each export format: (file name, contents).
    pub fn exports(&self) -> Vec<(&'static str, String)> {
        let name = identifier(&self.target);
        [
            ("formula.txt", Format::Text),
            ("formula.tex", Format::Latex),
            ("formula.py", Format::Python),
            ("formula.rs", Format::Rust),
        ]
        .into_iter()
        .map(|(file, format)| (file, export(&self.tree, format, &self.inputs, &name)))
        .collect()
    }

    /// The model's value at named parameter values (missing inputs are an error).
    pub fn predict(&self, parameters: &BTreeMap<String, f64>) -> Result<f64, String> {
        let x: Vec<f64> = self
            .inputs
            .iter()
            .map(|i| parameters.get(i).copied().ok_or_else(|| format!("model of `{}` needs `{i}`", self.target)))
            .collect::<Result<_, _>>()?;
        Ok(self.tree.evaluate(&x))
    }
}

fn identifier(name: &str) -> String {
    let s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    if s.starts_with(|c: char| c.is_ascii_digit()) {
        format!("m_{s}")
    } else {
        s
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ModelsError {
    #[error("cannot read {path}: {message}")]
    Unreadable { path: String, message: String },
    #[error("{path} is not a gepdem model.json: {message}")]
    Malformed { path: String, message: String },
    #[error("no model.json in {0} or its sub-directories; write them with `gepdem regress --out`")]
    Empty(String),
    #[error("{dir}: two models of `{target}` ({first} and {second})")]
    Duplicate { dir: String, target: String, first: String, second: String },
}

/// The models in `dir`, by target.
pub fn load_dir(dir: &Path) -> Result<BTreeMap<String, (PathBuf, SavedModel)>, ModelsError> {
    let mut files = vec![dir.join("model.json")];
    if let Ok(entries) = std::fs::read_dir(dir) {
        let mut subdirs: Vec<PathBuf> = entries.filter_map(Result::ok).map(|e| e.path().join("model.json")).collect();
        subdirs.sort();
        files.extend(subdirs);
    }
    let mut out: BTreeMap<String, (PathBuf, SavedModel)> = BTreeMap::new();
    for path in files.into_iter().filter(|p| p.is_file()) {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| ModelsError::Unreadable { path: shown.clone(), message: e.to_string() })?;
        let model: SavedModel = serde_json::from_str(&text)
            .map_err(|e| ModelsError::Malformed { path: shown.clone(), message: e.to_string() })?;
        if let Some((first, _)) = out.get(&model.target) {
            return Err(ModelsError::Duplicate {
                dir: dir.display().to_string(),
                target: model.target,
                first: first.display().to_string(),
                second: shown,
            });
        }
        out.insert(model.target.clone(), (path, model));
    }
    if out.is_empty() {
        return Err(ModelsError::Empty(dir.display().to_string()));
    }
    Ok(out)
}
