//! The UT virtual experiment on native and LIGGGHTS: Table 4 and five points
//! of the bulk Latin hypercube (docs/bulk_ranges.csv, samples 1, 2, 4, 6, 8,
//! as in tests/lammps_ut_crosscheck.rs), within the same tolerances
//! (`tests/common/ut_crosscheck.rs`).
#![cfg(feature = "liggghts")]

mod common;

use common::ut_crosscheck::{compare_ut, latin_hypercube_points};

#[test]
fn ut_at_table_4_agrees_between_native_and_liggghts() {
    compare_ut("Table 4", "liggghts", vec![], 1);
}

#[test]
fn ut_at_five_latin_hypercube_points_agrees_between_native_and_liggghts() {
    for (label, set, seed) in latin_hypercube_points() {
        compare_ut(&label, "liggghts", set, seed);
    }
}
