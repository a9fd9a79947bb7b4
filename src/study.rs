//! Parameter studies over geometry (paper §4.4): which runs to make and how to
//! tabulate them. The CLI runs them and writes the files.

use serde::Serialize;

/// The paper's adhesive thicknesses for the fracture-energy study (Fig. 18), mm.
pub const FRACTURE_THICKNESSES_MM: [f64; 10] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];

/// The paper's Fig. 18(a) values quoted in the text: G_IC at 0.1 mm and its peak at 0.9 mm (N/mm).
pub const PAPER_MODE_I: [(f64, f64); 2] = [(0.1, 0.58), (0.9, 3.32)];

#[derive(Clone, Debug, Serialize)]
pub struct ThicknessPoint {
    pub thickness_mm: f64,
    pub mode_i_fracture_energy_n_per_mm: Option<f64>,
    pub mode_ii_fracture_energy_n_per_mm: Option<f64>,
    pub normal_peak_traction_mpa: Option<f64>,
    pub shear_peak_traction_mpa: Option<f64>,
    pub particles: usize,
}

/// Whether a series rises overall: its last value above its first, and most steps upward.
pub fn rises(values: &[f64]) -> bool {
    let ups = values.windows(2).filter(|w| w[1] > w[0]).count();
    values.len() >= 2 && values[values.len() - 1] > values[0] && 2 * ups >= values.len() - 1
}

pub fn csv(points: &[ThicknessPoint]) -> String {
    let mut s = String::from(
        "thickness_mm,mode_i_fracture_energy_n_per_mm,mode_ii_fracture_energy_n_per_mm,normal_peak_traction_mpa,shear_peak_traction_mpa,particles\n",
    );
    let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6e}"));
    for p in points {
        s.push_str(&format!(
            "{},{},{},{},{},{}\n",
            p.thickness_mm,
            cell(p.mode_i_fracture_energy_n_per_mm),
            cell(p.mode_ii_fracture_energy_n_per_mm),
            cell(p.normal_peak_traction_mpa),
            cell(p.shear_peak_traction_mpa),
            p.particles
        ));
    }
    s
}
