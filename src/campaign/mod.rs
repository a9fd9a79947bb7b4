//! Latin-hypercube campaigns of virtual experiments (paper §3.1, §4.2): the
//! design, the samples it yields, and the data set they fill.
//! `run` executes a campaign; this module holds what does not touch files.

pub mod run;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::sampling;

pub const DESIGNS_TOML: &str = include_str!("../../data/designs.toml");

/// Candidate hypercubes tried for the maximin criterion.
const MAXIMIN_CANDIDATES: usize = 100;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub key: String,
    pub min: f64,
    pub max: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Design {
    pub description: String,
    /// The virtual test every sample runs.
    pub test: String,
    pub parameters: Vec<Range>,
}

#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    #[error("unknown design `{0}`; built in: {1}")]
    Unknown(String, String),
    #[error("malformed design file {path}: {message}")]
    Malformed { path: String, message: String },
    #[error("design `{design}`: range of `{key}` is [{min}, {max}]; it needs min < max")]
    EmptyRange { design: String, key: String, min: f64, max: f64 },
}

pub fn builtin_designs() -> BTreeMap<String, Design> {
    toml::from_str(DESIGNS_TOML).expect("the embedded designs parse")
}

/// A design by name, from `file` if given (same format as data/designs.toml), else built in.
pub fn design(name: &str, file: Option<(&str, &str)>) -> Result<Design, DesignError> {
    let designs: BTreeMap<String, Design> = match file {
        Some((path, text)) => toml::from_str(text)
            .map_err(|e| DesignError::Malformed { path: path.into(), message: e.to_string().trim_end().into() })?,
        None => builtin_designs(),
    };
    let design = designs
        .get(name)
        .cloned()
        .ok_or_else(|| DesignError::Unknown(name.into(), designs.keys().cloned().collect::<Vec<_>>().join(", ")))?;
    for r in &design.parameters {
        if !(r.min < r.max) {
            return Err(DesignError::EmptyRange { design: name.into(), key: r.key.clone(), min: r.min, max: r.max });
        }
    }
    Ok(design)
}

/// One point of the hypercube, with the packing seed it runs with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub index: usize,
    pub seed: u64,
    /// (key, value) in design order.
    pub values: Vec<(String, f64)>,
}

impl Sample {
    /// The `--set KEY=VALUE` overrides this sample applies to the base parameters.
    pub fn overrides(&self) -> Vec<String> {
        self.values.iter().map(|(k, v)| format!("{k}={v}")).collect()
    }

    /// What this sample's run costs relative to the others, where the design
    /// varies the packing's resolution: particles grow as r_min⁻² and steps
    /// as r_min⁻¹. 1 where it does not.
    pub fn relative_cost(&self) -> f64 {
        self.values.iter().find(|(k, _)| k == "rmin_mm" || k == "material.rmin_mm").map_or(1.0, |&(_, r)| r.powi(-3))
    }
}

/// The whole campaign's samples: the same for every shard and every restart.
pub fn samples(design: &Design, n: usize, seed: u64) -> Vec<Sample> {
    let ranges: Vec<(f64, f64)> = design.parameters.iter().map(|r| (r.min, r.max)).collect();
    sampling::latin_hypercube(n, ranges.len(), MAXIMIN_CANDIDATES, seed)
        .iter()
        .enumerate()
        .map(|(index, unit)| Sample {
            index,
            // Each sample's packing seed depends on its index only, not on who runs it or when.
            seed: seed.wrapping_mul(1_000_003).wrapping_add(index as u64),
            values: design.parameters.iter().map(|r| r.key.clone()).zip(sampling::scale(unit, &ranges)).collect(),
        })
        .collect()
}

/// `I/N` (1-based): which samples this shard runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("bad shard `{s}`: expected I/N with 1 ≤ I ≤ N, e.g. 2/8");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    pub fn owns(&self, sample: usize) -> bool {
        sample % self.count == self.index - 1
    }
}

/// One line of dataset.csv.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub sample: usize,
    pub seed: u64,
    pub values: Vec<f64>,
    pub ok: bool,
    pub properties: Vec<Option<f64>>,
    pub reason: String,
}

/// The data set's columns: inputs, then the test's properties (units in the names).
pub fn header(design: &Design, properties: &[String]) -> String {
    let mut cols = vec!["sample".to_string(), "seed".to_string()];
    cols.extend(design.parameters.iter().map(|r| r.key.clone()));
    cols.push("status".into());
    cols.extend(properties.iter().cloned());
    cols.push("failure_reason".into());
    cols.join(",")
}

impl Row {
    pub fn to_csv(&self) -> String {
        let mut cells = vec![self.sample.to_string(), self.seed.to_string()];
        cells.extend(self.values.iter().map(|v| format!("{v:.12e}")));
        cells.push(if self.ok { "ok" } else { "failed" }.into());
        cells.extend(self.properties.iter().map(|p| p.map_or(String::new(), |v| format!("{v:.12e}"))));
        // The reason is free text: keep it one CSV cell.
        cells.push(format!("\"{}\"", self.reason.replace('"', "'").replace('\n', " ")));
        cells.join(",")
    }

    /// The sample index of a data-set line, if the line is complete.
    pub fn sample_of(line: &str) -> Option<usize> {
        line.split(',').next()?.parse().ok()
    }
}
