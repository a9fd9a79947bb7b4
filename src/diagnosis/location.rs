//! Where in the specimen a gap lies: at the phase where it opens, the base
//! model's specimen is cut into regions (adhesive layer, each adherend) and
//! slices along its length, and the slices where compression, damage and
//! adherend stress concentrate are named after the nearest fixture (load
//! nose, support, grip, pin), so that the answer reads "compression, adhesive
//! layer, near load_nose".

use std::collections::BTreeMap;

use serde::Serialize;

use crate::engine::Frame;
use crate::specimen::joint::{ADHEREND_BOTTOM, ADHEREND_TOP, ADHESIVE};

/// Slices along the specimen's length.
const SLICES: usize = 12;

#[derive(Clone, Debug, Serialize)]
pub struct HotSpot {
    /// `compression`, `damage` or `adherend_stress`.
    pub field: &'static str,
    pub unit: &'static str,
    pub region: String,
    /// The fixture (scene group) nearest the slice, if any.
    pub near: Option<String>,
    pub x_mm: f64,
    pub value: f64,
    /// The slice's value over the mean of all slices of the same regions.
    pub contrast: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Location {
    pub test: String,
    pub phase: String,
    pub frame_time_s: f64,
    pub hot_spots: Vec<HotSpot>,
    pub summary: String,
}

fn region_of(groups: &BTreeMap<String, Vec<u32>>, particles: usize) -> Vec<&'static str> {
    let mut region = vec!["specimen"; particles];
    for (name, label) in
        [(ADHESIVE, "adhesive layer"), (ADHEREND_BOTTOM, "bottom adherend"), (ADHEREND_TOP, "top adherend")]
    {
        for &i in groups.get(name).map(Vec::as_slice).unwrap_or(&[]) {
            if let Some(r) = region.get_mut(i as usize) {
                *r = label;
            }
        }
    }
    region
}

/// Centroid x of every group that is a fixture, not a material region.
fn landmarks(frame: &Frame, groups: &BTreeMap<String, Vec<u32>>) -> Vec<(String, f64)> {
    groups
        .iter()
        .filter(|(name, m)| ![ADHESIVE, ADHEREND_BOTTOM, ADHEREND_TOP].contains(&name.as_str()) && !m.is_empty())
        .filter_map(|(name, members)| {
            let xs: Vec<f64> = members.iter().filter_map(|&i| frame.position_m.get(i as usize)).map(|p| p[0]).collect();
            (!xs.is_empty()).then(|| (name.clone(), xs.iter().sum::<f64>() / xs.len() as f64))
        })
        .collect()
}

/// The hot spots of `frame` (whose particles are those of `groups`' scene).
pub fn locate(frame: &Frame, groups: &BTreeMap<String, Vec<u32>>, test: &str, phase: &str) -> Location {
    let region = region_of(groups, frame.position_m.len());
    let (x0, x1) =
        frame.position_m.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
    let slice_of = |x: f64| {
        (((x - x0) / (x1 - x0).max(f64::MIN_POSITIVE)) * SLICES as f64).floor().clamp(0.0, SLICES as f64 - 1.0) as usize
    };
    // (region, slice) → (bonds, broken, compression sum, |stress| sum, intact)
    let mut acc: BTreeMap<(&str, usize), [f64; 5]> = BTreeMap::new();
    for (k, pair) in frame.bond_pair.iter().enumerate() {
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        if i >= region.len() || j >= region.len() {
            continue;
        }
        let r = if region[i] == region[j] { region[i] } else { "interface" };
        let x = 0.5 * (frame.position_m[i][0] + frame.position_m[j][0]);
        let a = acc.entry((r, slice_of(x))).or_insert([0.0; 5]);
        a[0] += 1.0;
        if frame.bond_state.get(k).copied().unwrap_or(0) == 2 {
            a[1] += 1.0;
        } else {
            let s = frame.bond_normal_stress_pa.get(k).copied().unwrap_or(0.0);
            a[2] += (-s).max(0.0);
            a[3] += s.abs();
            a[4] += 1.0;
        }
    }
    let marks = landmarks(frame, groups);
    let near = |x: f64| {
        marks
            .iter()
            .min_by(|a, b| (a.1 - x).abs().total_cmp(&(b.1 - x).abs()))
            .filter(|m| (m.1 - x).abs() <= 1.5 * (x1 - x0) / SLICES as f64)
            .map(|m| m.0.clone())
    };
    let slice_centre = |s: usize| x0 + (s as f64 + 0.5) * (x1 - x0) / SLICES as f64;
    let fields: [(&'static str, &'static str, fn(&str) -> bool, fn(&[f64; 5]) -> Option<f64>); 3] = [
        (
            "compression",
            "Pa",
            |r| r == "adhesive layer" || r == "specimen" || r == "interface",
            |a| (a[4] > 0.0).then(|| a[2] / a[4]),
        ),
        (
            "damage",
            "-",
            |r| r == "adhesive layer" || r == "specimen" || r == "interface",
            |a| (a[0] > 0.0).then(|| a[1] / a[0]),
        ),
        ("adherend_stress", "Pa", |r| r.ends_with("adherend"), |a| (a[4] > 0.0).then(|| a[3] / a[4])),
    ];
    let mut hot_spots = Vec::new();
    for (field, unit, in_region, value_of) in fields {
        let values: Vec<(&str, usize, f64)> = acc
            .iter()
            .filter(|((r, _), _)| in_region(r))
            .filter_map(|((r, s), a)| value_of(a).map(|v| (*r, *s, v)))
            .collect();
        let Some(&(r, s, v)) = values.iter().max_by(|a, b| a.2.total_cmp(&b.2)) else { continue };
        let mean = values.iter().map(|t| t.2).sum::<f64>() / values.len() as f64;
        if !(v > 0.0) {
            continue;
        }
        hot_spots.push(HotSpot {
            field,
            unit,
            region: r.into(),
            near: near(slice_centre(s)),
            x_mm: slice_centre(s) * 1e3,
            value: v,
            contrast: if mean > 0.0 { v / mean } else { 1.0 },
        });
    }
    hot_spots.sort_by(|a, b| b.contrast.total_cmp(&a.contrast));
    let words: Vec<String> = hot_spots
        .iter()
        .map(|h| {
            let place =
                h.near.as_ref().map_or(format!("at x = {:.1} mm", h.x_mm), |n| format!("near {}", n.replace('_', " ")));
            format!(
                "{} peaks {} ({:.1}× its mean), {}, {}",
                h.field.replace('_', " "),
                place,
                h.contrast,
                h.region,
                test
            )
        })
        .collect();
    Location {
        test: test.into(),
        phase: phase.into(),
        frame_time_s: frame.time_s,
        summary: if words.is_empty() { "no bonds to read".into() } else { words.join("; ") },
        hot_spots,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compression_under_a_fixture_is_found_and_named_after_it() {
        // A row of 24 adhesive discs along x, bonded in a chain; the bonds
        // around x = 18 mm are compressed, a "load_nose" group sits there.
        let n = 24;
        let frame = Frame {
            position_m: (0..n).map(|i| [i as f64 * 1e-3, 0.0]).collect(),
            bond_pair: (0..n as u32 - 1).map(|i| [i, i + 1]).collect(),
            bond_state: vec![0; n - 1],
            bond_normal_stress_pa: (0..n - 1).map(|i| if (17..19).contains(&i) { -5e5 } else { 1e4 }).collect(),
            ..Frame::default()
        };
        let groups: BTreeMap<String, Vec<u32>> =
            [(ADHESIVE.to_string(), (0..n as u32).collect()), ("load_nose".to_string(), vec![18])].into();
        let l = locate(&frame, &groups, "ENF", "post-peak softening");
        let c = l.hot_spots.iter().find(|h| h.field == "compression").unwrap();
        assert_eq!(c.near.as_deref(), Some("load_nose"));
        assert!((c.x_mm - 18.0).abs() < 2.0, "{c:?}");
        assert!(l.summary.starts_with("compression peaks near load nose"), "{}", l.summary);
    }
}
