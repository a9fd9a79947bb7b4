//! Campaigns: kill -9 and resume, shards and merge, bad input.

mod common;

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const DESIGN: &str = r#"
[small]
description = "three bulk parameters, for the tests"
test = "ut"
parameters = [
    { key = "sb_emod_mpa", min = 1.0, max = 6.0 },
    { key = "sb_ref_str_mpa", min = 1.0, max = 10.0 },
    { key = "beta", min = 0.1, max = 1.0 },
]
"#;

const BASE: [&str; 8] =
    ["--set", "length_mm=6", "--set", "width_mm=2", "--set", "gauge_length_mm=3", "--set", "max_strain=0.6"];

fn campaign_command(design: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(common::gepdem_bin());
    c.args(["campaign", "--design", "small", "--design-file"]).arg(design);
    c.args(["--samples", "8", "--seed", "5", "--workers", "2", "--out"]).arg(out);
    c.args(BASE).args(extra);
    c
}

fn ok(o: Output) {
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
}

fn dataset(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("dataset.csv")).unwrap()
}

fn data_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("dataset.csv")).map_or(0, |t| t.lines().count().saturating_sub(1))
}

#[test]
fn a_killed_campaign_resumes_to_the_uninterrupted_data_set_and_shards_merge_to_it() {
    let tmp = tempfile::tempdir().unwrap();
    let design = tmp.path().join("design.toml");
    std::fs::write(&design, DESIGN).unwrap();

    let whole = tmp.path().join("whole");
    ok(campaign_command(&design, &whole, &[]).output().unwrap());
    let reference = dataset(&whole);
    assert_eq!(reference.lines().count(), 9, "header + 8 samples:\n{reference}");
    assert!(reference.lines().skip(1).all(|l| l.contains(",ok,")), "every sample should succeed:\n{reference}");

    // kill -9 once a few samples are in, then resume.
    let killed = tmp.path().join("killed");
    let mut child = campaign_command(&design, &killed, &[]).spawn().unwrap();
    let t0 = Instant::now();
    while data_rows(&killed) < 2 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = data_rows(&killed);
    assert!((2..8).contains(&before), "the kill should land mid-campaign ({before} rows)");
    let resumed = campaign_command(&design, &killed, &["--resume"]).output().unwrap();
    let said = String::from_utf8_lossy(&resumed.stdout).into_owned();
    ok(resumed);
    assert!(said.contains("already done"), "{said}");
    assert_eq!(dataset(&killed), reference, "resumed data set differs from the uninterrupted one");

    // A sample that finished but lost its data-set line (killed between the
    // two writes) is read back from the run store on resume, not run again:
    // its folder, written only by a run, stays away.
    let lost = tmp.path().join("lost");
    copy_tree(&whole, &lost);
    let kept: Vec<&str> = reference.lines().filter(|l| !l.starts_with("3,") && !l.starts_with("4,")).collect();
    assert_eq!(kept.len(), 7, "the rows of samples 3 and 4 should be dropped:\n{reference}");
    std::fs::write(lost.join("dataset.csv"), format!("{}\n", kept.join("\n"))).unwrap();
    std::fs::remove_dir_all(lost.join("samples/00003")).unwrap();
    ok(campaign_command(&design, &lost, &["--resume"]).output().unwrap());
    assert_eq!(dataset(&lost), reference, "a kept sample read back differs from its run");
    assert!(!lost.join("samples/00003").exists(), "sample 3 was run again although its run was kept");

    // Two shards, merged.
    let (s1, s2, merged) = (tmp.path().join("s1"), tmp.path().join("s2"), tmp.path().join("merged"));
    ok(campaign_command(&design, &s1, &["--shard", "1/2"]).output().unwrap());
    ok(campaign_command(&design, &s2, &["--shard", "2/2"]).output().unwrap());
    assert_eq!(data_rows(&s1) + data_rows(&s2), 8);
    let m = Command::new(common::gepdem_bin())
        .args(["campaign", "merge", "--out"])
        .arg(&merged)
        .arg(&s1)
        .arg(&s2)
        .output()
        .unwrap();
    ok(m);
    assert_eq!(dataset(&merged), reference, "merged shards differ from the whole campaign");
    assert!(merged.join("samples/00007/result.json").exists());

    // A second shard alone does not make a whole.
    let partial = Command::new(common::gepdem_bin())
        .args(["campaign", "merge", "--out"])
        .arg(tmp.path().join("p"))
        .arg(&s2)
        .output()
        .unwrap();
    assert!(!partial.status.success() && String::from_utf8_lossy(&partial.stderr).contains("missing"));

    // Resuming with different settings is refused, not mixed in.
    let mismatch = campaign_command(&design, &whole, &["--resume", "--set", "beta=0.5"]).output().unwrap();
    assert!(!mismatch.status.success());
    assert!(String::from_utf8_lossy(&mismatch.stderr).contains("different settings"));
}

#[test]
fn bad_campaign_input_is_refused_with_its_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c");
    let run = |args: &[&str]| {
        Command::new(common::gepdem_bin()).arg("campaign").args(args).arg("--out").arg(&out).output().unwrap()
    };
    for (args, needle) in [
        (vec!["--samples", "4", "--shard", "3/2"], "bad shard `3/2`"),
        (vec!["--samples", "4", "--design", "nonsense"], "unknown design `nonsense`"),
        (vec!["--samples", "0"], "at least 1"),
        (vec!["--samples", "4", "--set", "porosity=2"], "material.porosity"),
    ] {
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // The interlaminar design runs both interlaminar models per sample.
    let o = run(&["--samples", "3", "--design", "interlaminar"]);
    ok(o);
    let header = dataset(&out).lines().next().unwrap_or_default().to_string();
    for column in
        ["sb_kratio", "beta", "sb_ref_str_mpa", "mode_i_fracture_energy_n_per_mm", "mode_ii_fracture_energy_n_per_mm"]
    {
        assert!(header.contains(column), "{column} not in {header}");
    }
    assert_eq!(data_rows(&out), 3);
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}
