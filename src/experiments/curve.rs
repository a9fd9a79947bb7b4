//! One specimen's measured curve and what its columns measure, shared by
//! the manifest loader and the specimen conversions.

use std::path::PathBuf;

use serde::Serialize;

/// What a curve's columns measure, in SI after conversion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Quantity {
    /// Dimensionless strain.
    Strain,
    /// Metres.
    Displacement,
    /// Pascals.
    Stress,
    /// Newtons.
    Load,
    /// Newtons per metre of width.
    LoadPerWidth,
}

/// One specimen's curve, converted to SI.
#[derive(Clone, Debug, Serialize)]
pub struct Curve {
    pub file: PathBuf,
    pub x_quantity: Quantity,
    pub y_quantity: Quantity,
    pub x_column: String,
    pub y_column: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub time_s: Option<Vec<f64>>,
    /// An extensometer's strain beside a displacement column (UT).
    pub extensometer_strain: Option<Vec<f64>>,
    /// The curve as the file gave it (SI), before the specimen's dimensions
    /// turned it into the test's quantities.
    pub raw: RawCurve,
    /// What the conversion assumed, for a report.
    pub notes: Vec<String>,
    /// The file line of each point, for messages.
    #[serde(skip)]
    pub lines: Vec<usize>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct RawCurve {
    pub x_quantity: Option<Quantity>,
    pub y_quantity: Option<Quantity>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}
