//! A lab test as its machine wrote it, reduced: each specimen's curve, once
//! the specimen's dimensions have turned it into the test's quantities
//! (`experiments::specimen`), goes through the same reduction a virtual
//! test of that kind uses. Nothing here reads or writes a file.

use std::collections::BTreeMap;

use serde::Serialize;

use super::traction_separation::{self, FRACTURE_THRESHOLD};
use super::{bulk, cbbm, lap_joint};
use crate::experiments::{specimen, Curve, ExperimentTest, Quantity, Role};

/// One property of one specimen; `None` where the curve does not show it
/// (no peak reached, no propagation).
#[derive(Clone, Debug, Serialize)]
pub struct SpecimenReading {
    pub file: String,
    /// Keyed by name, the unit in the name (`tensile_strength_mpa`).
    pub properties: BTreeMap<String, Option<f64>>,
    pub notes: Vec<String>,
    /// DCB and ENF: the R-curve, equivalent crack (mm) against G (N/mm).
    pub r_curve: Option<RCurve>,
}

#[derive(Clone, Debug, Serialize)]
pub struct RCurve {
    pub equivalent_crack_mm: Vec<f64>,
    pub energy_release_rate_n_per_mm: Vec<f64>,
}

/// Mean and sample standard deviation over the specimens that show a property.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Summary {
    pub mean: f64,
    pub std_dev: f64,
    pub specimens: usize,
    pub of: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct TestReduction {
    pub name: String,
    pub test: String,
    pub role: Role,
    pub specimens: Vec<SpecimenReading>,
    pub summary: BTreeMap<String, Summary>,
}

/// A test that cannot be reduced, with what is wrong (the caller adds the manifest's file and line).
#[derive(Debug)]
pub struct ReductionError {
    pub test: String,
    pub line: usize,
    pub message: String,
}

pub fn reduce(t: &ExperimentTest) -> Result<TestReduction, ReductionError> {
    let fail = |message: String| ReductionError { test: t.name.clone(), line: t.specimen_line, message };
    let dims = &t.entry.specimen;
    let mut specimens = Vec::new();
    for c in &t.curves {
        let file = c.file.display().to_string();
        let need = |name: &str| {
            dims.get(name).copied().ok_or_else(|| fail(specimen::missing(&t.entry.test, dims, name, &file)))
        };
        let mut reading = match t.entry.test.as_str() {
            "ut" => reduce_ut(c, dims, &file).map_err(fail)?,
            "dcb" | "enf" => {
                let h = need("arm_thickness_mm")? * 1e-3;
                let a0 = need("initial_crack_mm")? * 1e-3;
                let half_span = if t.entry.test == "enf" { Some(need("half_span_mm")? * 1e-3) } else { None };
                reduce_fracture(c, dims, &file, h, a0, half_span).map_err(fail)?
            }
            "slj" => reduce_lap_joint(c),
            "normal" | "shear" | "interlaminar" => reduce_bonded(c, dims, &t.entry.test, &file).map_err(fail)?,
            other => return Err(fail(format!("no lab reduction for a `{other}` test"))),
        };
        reading.notes.splice(0..0, c.notes.iter().cloned());
        specimens.push(reading);
    }
    let mut summary = BTreeMap::new();
    let names: Vec<String> = specimens.first().map(|s| s.properties.keys().cloned().collect()).unwrap_or_default();
    for name in names {
        let values: Vec<f64> = specimens.iter().filter_map(|s| s.properties.get(&name).copied().flatten()).collect();
        if values.is_empty() {
            continue;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var =
            if values.len() > 1 { values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
        summary.insert(name, Summary { mean, std_dev: var.sqrt(), specimens: values.len(), of: specimens.len() });
    }
    Ok(TestReduction { name: t.name.clone(), test: t.entry.test.clone(), role: t.entry.role, specimens, summary })
}

fn reading(file: &str, properties: Vec<(&str, Option<f64>)>) -> SpecimenReading {
    SpecimenReading {
        file: file.to_string(),
        properties: properties.into_iter().map(|(k, v)| (k.to_string(), v.filter(|v| v.is_finite()))).collect(),
        notes: Vec::new(),
        r_curve: None,
    }
}

fn reduce_ut(c: &Curve, dims: &BTreeMap<String, f64>, file: &str) -> Result<SpecimenReading, String> {
    if c.y_quantity != Quantity::Stress {
        let key = if dims.contains_key("width_mm") { "thickness_mm" } else { "width_mm" };
        return Err(specimen::missing("ut", dims, key, file));
    }
    if c.x_quantity != Quantity::Strain {
        return Err(specimen::missing("ut", dims, "gauge_length_mm", file));
    }
    let stress_mpa: Vec<f64> = c.y.iter().map(|s| s * 1e-6).collect();
    let p = bulk::bulk(&c.x, &stress_mpa).ok_or_else(|| format!("{file}: the curve has no peak"))?;
    let failed = !bulk::ends_rising(&c.x, &stress_mpa);
    let mut r = reading(
        file,
        vec![
            ("tensile_strength_mpa", Some(p.tensile_strength_mpa).filter(|_| failed)),
            ("peak_strain", Some(p.peak_strain).filter(|_| failed)),
            ("secant_modulus_mpa", p.secant_modulus_mpa),
            ("initial_modulus_mpa", p.initial_modulus_mpa),
            ("energy_to_failure_mj_m3", Some(p.energy_to_failure_mj_m3).filter(|_| failed)),
            ("max_stress_mpa", Some(p.tensile_strength_mpa)),
            ("strain_at_max_stress", Some(p.peak_strain)),
        ],
    );
    if !failed {
        r.notes.push(format!(
            "the curve ends while still rising (at a strain of {:.3}, {:.4} MPa): the specimen had not failed, so \
             f_t, ε_p and the energy to failure are not measured; the largest stress reached is max_stress_mpa",
            p.peak_strain, p.tensile_strength_mpa
        ));
    }
    if p.secant_modulus_mpa.is_none() {
        r.notes.push(format!(
            "the curve does not reach a strain of {} before its peak: no secant modulus",
            bulk::SECANT_STRAIN
        ));
    }
    Ok(r)
}

/// DCB (no `half_span`) or ENF by CBBM.
fn reduce_fracture(
    c: &Curve,
    dims: &BTreeMap<String, f64>,
    file: &str,
    h: f64,
    a0: f64,
    half_span: Option<f64>,
) -> Result<SpecimenReading, String> {
    let test = if half_span.is_some() { "enf" } else { "dcb" };
    if c.y_quantity != Quantity::LoadPerWidth {
        return Err(specimen::missing(test, dims, "width_mm", file));
    }
    let gpa = |name: &str| dims.get(name).map(|v| v * 1e9);
    let moduli = cbbm::ArmModuli {
        longitudinal_pa: gpa("adherend_modulus_gpa"),
        transverse_pa: gpa("adherend_transverse_modulus_gpa"),
        shear_pa: gpa("adherend_shear_modulus_gpa"),
    };
    let (load, displacement) = (&c.y, &c.x);
    let c0 = cbbm::initial_compliance(load, displacement, cbbm::COMPLIANCE_WINDOW).ok_or_else(|| {
        format!(
            "{file}: no initial compliance: too few points before the peak with a load between {:.0} % and {:.0} % of it",
            100.0 * cbbm::COMPLIANCE_WINDOW.0,
            100.0 * cbbm::COMPLIANCE_WINDOW.1
        )
    })?;
    let reduced = match half_span {
        None => cbbm::cbbm_dcb(load, displacement, c0, a0, h, moduli),
        Some(l) => cbbm::cbbm_enf(load, displacement, c0, a0, l, h, moduli),
    }
    .ok_or_else(|| {
        format!(
            "{file}: CBBM finds no positive flexural modulus: the initial compliance {:.4} mm per N/mm is below the \
             shear part alone; check arm_thickness_mm and initial_crack_mm",
            c0 * 1e6
        )
    })?;
    let plateau = cbbm::plateau(load, &reduced);
    let (peak_k, peak) = super::peak(load).unwrap_or((0, f64::NAN));
    let width_m = dims.get("width_mm").map(|w| w * 1e-3);
    // The names of the virtual DCB's and ENF's properties, so that model and lab line up.
    let key = "fracture_energy_n_per_mm";
    let at_peak = if half_span.is_some() { "deflection_at_peak_mm" } else { "opening_at_peak_mm" };
    let mut r = reading(
        file,
        vec![
            ("peak_load_n", width_m.map(|w| peak * w)),
            ("peak_load_n_per_mm", Some(peak * 1e-3)),
            (at_peak, displacement.get(peak_k).map(|d| d * 1e3)),
            ("initial_compliance_mm_per_n_per_mm", Some(c0 * 1e6)),
            ("flexural_modulus_gpa", Some(reduced.flexural_modulus_pa * 1e-9)),
            (key, plateau.as_ref().map(|p| p.energy_release_rate_n_per_mm)),
        ],
    );
    match &plateau {
        Some(p) => r.notes.push(format!("{key}: {}", p.how)),
        None => {
            r.notes.push(format!("{key}: the curve ends at its peak, so no crack propagated and there is no plateau"))
        }
    }
    if moduli.longitudinal_pa.is_none() {
        r.notes.push("the arms' modulus is fitted from the initial compliance (CBBM's E_f)".into());
    }
    let points: Vec<(f64, f64)> = reduced
        .equivalent_crack_m
        .iter()
        .zip(&reduced.energy_release_rate_j_m2)
        .enumerate()
        .filter(|(k, (a, g))| *k >= peak_k.min(1) && a.is_finite() && g.is_finite())
        .map(|(_, (a, g))| (a * 1e3, g * 1e-3))
        .collect();
    r.r_curve = Some(RCurve {
        equivalent_crack_mm: points.iter().map(|p| p.0).collect(),
        energy_release_rate_n_per_mm: points.iter().map(|p| p.1).collect(),
    });
    Ok(r)
}

fn reduce_lap_joint(c: &Curve) -> SpecimenReading {
    let displacement_mm: Vec<f64> = c.x.iter().map(|x| x * 1e3).collect();
    // Per width once the width is known (the virtual SLJ's quantities), else in newtons as written.
    let per_width = c.y_quantity == Quantity::LoadPerWidth;
    let (scale, unit) = if per_width { (1e-3, "n_per_mm") } else { (1.0, "n") };
    let load: Vec<f64> = c.y.iter().map(|v| v * scale).collect();
    let j = lap_joint::lap_joint(&displacement_mm, &load);
    let raw_peak_n =
        (c.raw.y_quantity == Some(Quantity::Load)).then(|| c.raw.y.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    let names = [
        format!("peak_load_{unit}"),
        format!("initial_stiffness_{unit}_per_mm"),
        format!("energy_to_failure_{}", unit.replacen("n", "n_mm", 1)),
    ];
    let mut r = reading(
        &c.file.display().to_string(),
        vec![
            (names[0].as_str(), j.map(|j| j.peak_load)),
            ("displacement_at_peak_mm", j.map(|j| j.displacement_at_peak_mm)),
            (names[1].as_str(), j.and_then(|j| j.stiffness_per_mm)),
            ("displacement_at_failure_mm", j.and_then(|j| j.displacement_at_failure_mm)),
            (names[2].as_str(), j.map(|j| j.energy_to_failure)),
        ],
    );
    if per_width {
        r.properties.insert("peak_load_n".into(), raw_peak_n);
    }
    if j.is_some_and(|j| j.displacement_at_failure_mm.is_none()) {
        r.notes.push(format!(
            "the recording stops before the load falls below {:.0} % of its peak: no displacement at failure",
            100.0 * lap_joint::FAILURE_LOAD_FRACTION
        ));
    }
    r
}

fn reduce_bonded(c: &Curve, dims: &BTreeMap<String, f64>, test: &str, file: &str) -> Result<SpecimenReading, String> {
    if c.y_quantity != Quantity::Stress {
        return Err(specimen::missing(test, dims, "bonded_area_mm2", file));
    }
    let separation_mm: Vec<f64> = c.x.iter().map(|x| x * 1e3).collect();
    let traction_mpa: Vec<f64> = c.y.iter().map(|y| y * 1e-6).collect();
    let law = traction_separation::traction_separation(&separation_mm, &traction_mpa, FRACTURE_THRESHOLD);
    let peak = traction_mpa.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut r = reading(
        file,
        vec![
            ("peak_traction_mpa", Some(peak)),
            ("separation_at_peak_mm", law.map(|l| l.separation_at_peak_mm)),
            ("separation_at_failure_mm", law.map(|l| l.separation_at_failure_mm)),
            ("fracture_energy_n_per_mm", law.map(|l| l.fracture_energy_n_per_mm)),
        ],
    );
    if law.is_none() {
        r.notes.push(format!(
            "the traction never falls below {:.0} % of its peak: the layer had not failed when the recording stopped",
            100.0 * FRACTURE_THRESHOLD
        ));
    }
    Ok(r)
}
