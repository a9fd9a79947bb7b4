//! Tabular data sets for regression: a campaign's dataset.csv or any CSV with
//! a header row. Loading checks what a fit needs and names the file, row and
//! column of anything wrong.

use std::path::Path;

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::gep::Data;

/// The inputs and the target of a regression, over the usable rows.
#[derive(Clone, Debug)]
pub struct Table {
    pub inputs: Vec<String>,
    pub target: String,
    pub data: Data,
    /// Rows a campaign marked as failed, left out.
    pub skipped_failed: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("cannot read {path}: {message}")]
    Unreadable { path: String, message: String },
    #[error("{path}: no column `{column}`; columns are: {available}")]
    MissingColumn { path: String, column: String, available: String },
    #[error("{path}:{line} (data row {row}), column `{column}`: `{value}` is not a finite number")]
    NotANumber { path: String, line: usize, row: usize, column: String, value: String },
    #[error("{path}, column `{column}` is constant ({value}) over all {rows} usable rows: it cannot explain anything")]
    ConstantColumn { path: String, column: String, value: f64, rows: usize },
    #[error("{path}: only {rows} usable rows; a fit needs at least {needed}")]
    TooFewRows { path: String, rows: usize, needed: usize },
    #[error("{path}: `{column}` is the target and cannot also be an input")]
    TargetAsInput { path: String, column: String },
}

/// Fewest rows a fit is attempted on.
pub const MIN_ROWS: usize = 6;

/// The default inputs of a campaign data set: the columns between `seed` and
/// `status`, which are the design's sampled parameters.
fn campaign_inputs(headers: &[String]) -> Option<Vec<String>> {
    let seed = headers.iter().position(|h| h == "seed")?;
    let status = headers.iter().position(|h| h == "status")?;
    (status > seed + 1).then(|| headers[seed + 1..status].to_vec())
}

/// Loads `target` and `inputs` (default: a campaign's sampled parameters, or
/// every other column) from the CSV at `path`. Rows whose `status` is not
/// `ok` are failed campaign samples and are left out.
pub fn load(path: &Path, target: &str, inputs: Option<&[String]>) -> Result<Table, DatasetError> {
    let shown = path.display().to_string();
    let unreadable =
        |e: &dyn std::fmt::Display| DatasetError::Unreadable { path: shown.clone(), message: e.to_string() };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(path).map_err(|e| unreadable(&e))?;
    let headers: Vec<String> = reader.headers().map_err(|e| unreadable(&e))?.iter().map(str::to_string).collect();
    let column = |name: &str| {
        headers.iter().position(|h| h == name).ok_or_else(|| DatasetError::MissingColumn {
            path: shown.clone(),
            column: name.into(),
            available: headers.join(", "),
        })
    };
    let inputs: Vec<String> = match inputs {
        Some(list) => list.to_vec(),
        None => campaign_inputs(&headers)
            .unwrap_or_else(|| headers.iter().filter(|h| *h != target && *h != "status").cloned().collect()),
    };
    if inputs.iter().any(|i| i == target) {
        return Err(DatasetError::TargetAsInput { path: shown, column: target.into() });
    }
    let target_index = column(target)?;
    let input_index: Vec<usize> = inputs.iter().map(|i| column(i)).collect::<Result<_, _>>()?;
    let status_index = headers.iter().position(|h| h == "status");
    let mut columns = vec![Vec::new(); inputs.len()];
    let mut y = Vec::new();
    let mut skipped_failed = 0;
    for (r, record) in reader.records().enumerate() {
        let record = record.map_err(|e| unreadable(&e))?;
        let line = r + 2;
        if let Some(s) = status_index {
            if record.get(s).is_some_and(|v| v != "ok") {
                skipped_failed += 1;
                continue;
            }
        }
        let number = |index: usize, name: &str| {
            let raw = record.get(index).unwrap_or("");
            raw.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| DatasetError::NotANumber {
                path: shown.clone(),
                line,
                row: r + 1,
                column: name.into(),
                value: raw.into(),
            })
        };
        y.push(number(target_index, target)?);
        for (k, (&index, name)) in input_index.iter().zip(&inputs).enumerate() {
            columns[k].push(number(index, name)?);
        }
    }
    if y.len() < MIN_ROWS {
        return Err(DatasetError::TooFewRows { path: shown, rows: y.len(), needed: MIN_ROWS });
    }
    for (name, values) in std::iter::once((target, &y)).chain(inputs.iter().map(String::as_str).zip(&columns)) {
        if values.iter().all(|v| *v == values[0]) {
            return Err(DatasetError::ConstantColumn {
                path: shown,
                column: name.into(),
                value: values[0],
                rows: y.len(),
            });
        }
    }
    Ok(Table { inputs, target: target.into(), data: Data { columns, y }, skipped_failed })
}

impl Data {
    /// A seeded random split: `train_fraction` of the rows for training, the rest for validation.
    pub fn split(&self, train_fraction: f64, seed: u64) -> (Data, Data) {
        let mut order: Vec<usize> = (0..self.rows()).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        let n_train = ((self.rows() as f64 * train_fraction).round() as usize).clamp(1, self.rows() - 1);
        let (train, validation) = order.split_at(n_train);
        (self.select(train), self.select(validation))
    }

    pub fn select(&self, rows: &[usize]) -> Data {
        Data {
            columns: self.columns.iter().map(|c| rows.iter().map(|&r| c[r]).collect()).collect(),
            y: rows.iter().map(|&r| self.y[r]).collect(),
        }
    }
}
