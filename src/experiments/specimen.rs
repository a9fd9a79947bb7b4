//! Specimen dimensions (`[tests.NAME.specimen]`): which keys each test
//! takes, what a raw load–displacement curve becomes once they are known,
//! and the checks that catch a load column no such specimen could carry.

use std::collections::BTreeMap;

use super::curve::{Curve, Quantity};

/// One dimension a test's specimen may give.
pub struct Key {
    pub name: &'static str,
    pub meaning: &'static str,
    /// Needed to reduce the test at all (even from a curve already per width).
    pub for_reduction: bool,
}

const fn key(name: &'static str, meaning: &'static str, for_reduction: bool) -> Key {
    Key { name, meaning, for_reduction }
}

const UT: &[Key] = &[
    key("width_mm", "the gauge section's width", false),
    key("thickness_mm", "the gauge section's thickness", false),
    key("gauge_length_mm", "the gauge length over which the displacement is measured", false),
];

const DCB: &[Key] = &[
    key("arm_thickness_mm", "one adherend arm's thickness h", true),
    key("width_mm", "the specimen's width b", false),
    key("initial_crack_mm", "the initial crack length a0, from the load line to the crack tip", true),
    key("adherend_modulus_gpa", "the arms' Young's modulus along the arm (fitted from C0 when left out)", false),
    key("adherend_transverse_modulus_gpa", "the arms' modulus through the thickness (orthotropic arms)", false),
    key("adherend_shear_modulus_gpa", "the arms' shear modulus (E/(2(1 + 0.3)) when left out)", false),
];

const ENF: &[Key] = &[
    key("arm_thickness_mm", "one adherend arm's thickness h", true),
    key("width_mm", "the specimen's width b", false),
    key("initial_crack_mm", "the initial crack length a0, from the support to the crack tip", true),
    key("half_span_mm", "half the distance between the supports, L", true),
    key("adherend_modulus_gpa", "the arms' Young's modulus (fitted from C0 when left out)", false),
    key("adherend_transverse_modulus_gpa", "the arms' modulus through the thickness (orthotropic arms)", false),
    key("adherend_shear_modulus_gpa", "the arms' shear modulus (E/(2(1 + 0.3)) when left out)", false),
];

const SLJ: &[Key] = &[
    key("overlap_mm", "the overlap length", false),
    key("width_mm", "the joint's width", false),
    key("adherend_thickness_mm", "each adherend's thickness", false),
    key("adhesive_thickness_mm", "the adhesive layer's thickness", false),
];

const BONDED: &[Key] = &[
    key("bonded_area_mm2", "the bonded area that carries the load", false),
    key("adhesive_thickness_mm", "the adhesive layer's thickness", false),
];

/// The keys `[tests.NAME.specimen]` takes for virtual test `test`.
pub fn keys(test: &str) -> &'static [Key] {
    match test {
        "ut" => UT,
        "dcb" => DCB,
        "enf" => ENF,
        "slj" => SLJ,
        "normal" | "shear" | "interlaminar" => BONDED,
        _ => &[],
    }
}

/// Refuses a key the test does not take, and a dimension that is not a
/// positive finite number. Errors are the message for the manifest's line.
pub fn check(test: &str, specimen: &BTreeMap<String, f64>) -> Result<(), String> {
    let known = keys(test);
    for (name, &value) in specimen {
        if !known.iter().any(|k| k.name == name) {
            let list = known.iter().map(|k| k.name).collect::<Vec<_>>().join(", ");
            return Err(if known.is_empty() {
                format!("specimen.{name}: a {test} test takes no specimen dimensions")
            } else {
                format!("specimen.{name}: not a {test} specimen dimension; it takes: {list}")
            });
        }
        if !(value.is_finite() && value > 0.0) {
            return Err(format!("specimen.{name} = {value} must be a positive number"));
        }
    }
    Ok(())
}

/// A dimension the reduction of `test` needs and that is missing, as the message that names it.
pub fn missing(test: &str, specimen: &BTreeMap<String, f64>, name: &str, file: &str) -> String {
    let meaning = keys(test).iter().find(|k| k.name == name).map_or("", |k| k.meaning);
    format!("specimen.{name} is missing: {file} needs {meaning} ({name}); the specimen table gives {}", given(specimen))
}

fn given(specimen: &BTreeMap<String, f64>) -> String {
    if specimen.is_empty() {
        "none".into()
    } else {
        specimen.keys().cloned().collect::<Vec<_>>().join(", ")
    }
}

/// Above this nominal stress (Pa) no adhesive, and no adherend in bending
/// (the strongest steels stop near 2 GPa), carries a load: such a column is
/// in the wrong unit (kN written as N) or belongs to another specimen.
pub const IMPOSSIBLE_STRESS_PA: f64 = 5e9;

/// A load below this share of the curve's largest, in magnitude, is a sign
/// convention (compression positive) rather than noise about zero.
pub const NEGATIVE_LOAD_SHARE: f64 = 0.05;

/// A raw curve's failure, with the point (index into the curve) it is at.
pub struct PointError {
    pub point: usize,
    pub column_is_load: bool,
    pub message: String,
}

/// Turns a curve as a machine wrote it (load in N against displacement) into
/// the quantities of the virtual test it is compared with, when the specimen
/// gives what that takes: stress against strain for UT, load per width for
/// DCB, ENF and SLJ, traction against separation for bonded butt and shear
/// specimens. A curve already in those quantities is left as it is. Returns
/// the notes a report should carry.
pub fn convert(test: &str, specimen: &BTreeMap<String, f64>, curve: &mut Curve) -> Result<Vec<String>, String> {
    let need = |name: &str| {
        specimen.get(name).copied().ok_or_else(|| missing(test, specimen, name, &curve.file.display().to_string()))
    };
    let mut notes = Vec::new();
    if curve.extensometer_strain.is_some() && test != "ut" {
        return Err(format!(
            "{}: a strain column beside the displacement is read as an extensometer, which only a ut test has",
            curve.file.display()
        ));
    }
    match test {
        "ut" => {
            if curve.y_quantity == Quantity::Load {
                let area = need("width_mm")? * need("thickness_mm")? * 1e-6;
                curve.y.iter_mut().for_each(|y| *y /= area);
                curve.y_quantity = Quantity::Stress;
            }
            if let Some(strain) = curve.extensometer_strain.clone() {
                curve.x = strain;
                curve.x_quantity = Quantity::Strain;
                notes.push("strain from the extensometer column".into());
            } else if curve.x_quantity == Quantity::Displacement {
                let gauge = need("gauge_length_mm")? * 1e-3;
                curve.x.iter_mut().for_each(|x| *x /= gauge);
                curve.x_quantity = Quantity::Strain;
                notes.push(format!(
                    "strain is the displacement over the {} mm gauge length: without an extensometer it includes \
                     the grips' compliance and any strain outside the gauge",
                    gauge * 1e3
                ));
            }
        }
        "dcb" | "enf" | "slj" => {
            if curve.y_quantity == Quantity::Load {
                let width = need("width_mm")? * 1e-3;
                curve.y.iter_mut().for_each(|y| *y /= width);
                curve.y_quantity = Quantity::LoadPerWidth;
            }
        }
        "normal" | "shear" | "interlaminar" => {
            if curve.y_quantity == Quantity::Load {
                let area = need("bonded_area_mm2")? * 1e-6;
                curve.y.iter_mut().for_each(|y| *y /= area);
                curve.y_quantity = Quantity::Stress;
            }
        }
        _ => {}
    }
    Ok(notes)
}

/// Catches a load column no specimen of this test could carry: negative
/// beyond noise, or a nominal stress beyond [`IMPOSSIBLE_STRESS_PA`]. Runs on
/// the converted curve, so that the stress is known wherever the dimensions are.
pub fn check_load(test: &str, specimen: &BTreeMap<String, f64>, curve: &Curve) -> Result<(), PointError> {
    let largest = curve.y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if let Some(k) = curve.y.iter().position(|&v| v < -NEGATIVE_LOAD_SHARE * largest) {
        let all_negative = curve.y.iter().all(|&v| v <= NEGATIVE_LOAD_SHARE * largest);
        return Err(PointError {
            point: k,
            column_is_load: true,
            message: if all_negative {
                "the load is negative throughout: is compression written as positive? a tension or opening test \
                 loads positive"
                    .into()
            } else {
                format!(
                    "a load of {:e} (SI) is negative beyond noise (more than {:.0} % of the curve's largest, {largest:e})",
                    curve.y[k],
                    100.0 * NEGATIVE_LOAD_SHARE
                )
            },
        });
    }
    let (peak_k, peak) =
        curve.y.iter().copied().enumerate().fold((0, f64::NEG_INFINITY), |a, (k, v)| if v > a.1 { (k, v) } else { a });
    let stress = nominal_stress(test, specimen, curve.y_quantity, peak);
    if let Some((stress, what)) = stress.filter(|(s, _)| *s > IMPOSSIBLE_STRESS_PA) {
        return Err(PointError {
            point: peak_k,
            column_is_load: true,
            message: format!(
                "the peak load means {what} of {:.3} GPa, beyond what any specimen of this test carries ({} GPa): \
                 is the column in another unit (kN written as N), or a dimension wrong?",
                stress * 1e-9,
                IMPOSSIBLE_STRESS_PA * 1e-9
            ),
        });
    }
    Ok(())
}

/// The stress (Pa) that a peak of `peak` (in the curve's SI quantity) puts on
/// the specimen, and what that stress is, when the dimensions give it.
fn nominal_stress(test: &str, specimen: &BTreeMap<String, f64>, y: Quantity, peak: f64) -> Option<(f64, &'static str)> {
    let mm = |name: &str| specimen.get(name).map(|v| v * 1e-3);
    match (test, y) {
        (_, Quantity::Stress) => Some((peak, "a nominal stress")),
        ("dcb", Quantity::LoadPerWidth) => {
            let (h, a) = (mm("arm_thickness_mm")?, mm("initial_crack_mm")?);
            Some((6.0 * peak * a / (h * h), "an arm bending stress 6Pa0/(bh^2)"))
        }
        ("enf", Quantity::LoadPerWidth) => {
            let (h, l) = (mm("arm_thickness_mm")?, mm("half_span_mm")?);
            Some((3.0 * peak * l / (4.0 * h * h), "a mid-span bending stress 3PL/(4bh^2)"))
        }
        ("slj", Quantity::LoadPerWidth) => Some((peak / mm("overlap_mm")?, "a mean shear stress over the overlap")),
        ("slj", Quantity::Load) => {
            Some((peak / (mm("overlap_mm")? * mm("width_mm")?), "a mean shear stress over the overlap"))
        }
        _ => None,
    }
}
