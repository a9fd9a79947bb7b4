//! The bulk-property ranges study of issue 2 / paper Fig. 6: a Latin hypercube
//! of `N` points over the Table 2 ranges (Table 1 held fixed), every point run
//! in uniaxial tension under both readings of `sb_cut`, and the ranges of
//! f_t, ε_p and E_s tabulated against the paper's.
//!
//!     cargo run --release --example bulk_property_ranges -- [N] [OUT_DIR]
//!
//! Writes OUT_DIR/bulk_ranges.csv (one row per run), OUT_DIR/bulk-property-ranges.md
//! (the table) and OUT_DIR/stress_strain_cloud_{gamma,one_minus_gamma}.svg.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use gepdem::config;
use gepdem::engine::EngineOptions;
use gepdem::output::plot;
use gepdem::sampling;
use gepdem::virtual_tests;

/// Table 2: keyword, range.
const TABLE_2: [(&str, f64, f64); 7] = [
    ("sb_emod_mpa", 1.0, 6.0),
    ("sb_kratio", 1.0, 10.0),
    ("sb_rmul", 0.2, 2.0),
    ("sb_ref_str_mpa", 1.0, 10.0),
    ("rmin_mm", 0.05, 0.2),
    ("alpha_a", 1.0, 1.5),
    ("beta", 0.1, 1.0),
];

/// Paper §3.1: the ranges its 300 virtual experiments spanned.
const PAPER: [(&str, f64, f64); 3] =
    [("tensile_strength_mpa", 0.3, 11.4), ("peak_strain", 0.1, 5.6), ("secant_modulus_mpa", 0.4, 13.9)];

/// Reported beside them; the paper says only that several specimens passed 4.0.
const EXTRA: &str = "grip_strain_at_failure";

struct Run {
    rule: &'static str,
    sample: usize,
    values: Vec<f64>,
    props: Vec<Option<f64>>,
    in_gauge: Option<f64>,
    wall_s: f64,
    curve: Vec<(f64, f64)>,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(50);
    let out = PathBuf::from(args.get(2).cloned().unwrap_or_else(|| "docs".into()));
    std::fs::create_dir_all(&out)?;
    let design = sampling::latin_hypercube(n, TABLE_2.len(), 200, 2024);
    let ranges: Vec<(f64, f64)> = TABLE_2.iter().map(|(_, lo, hi)| (*lo, *hi)).collect();
    let jobs: Vec<(&'static str, usize)> =
        ["gamma", "one_minus_gamma"].iter().flat_map(|&r| (0..n).map(move |k| (r, k))).collect();
    let started = Instant::now();
    let done = Mutex::new(0usize);
    // One worker per core, each taking the next job: an engine owns a thread
    // pool, and rayon workers blocked on another pool would start more jobs.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(1, |c| c.get());
    let run_one = |&(rule, k): &(&'static str, usize)| {
        let values = sampling::scale(&design[k], &ranges);
        let mut set: Vec<String> = TABLE_2.iter().zip(&values).map(|((key, _, _), v)| format!("{key}={v}")).collect();
        set.push(format!("sb_break={rule}"));
        let loaded = config::load(None, &set).expect("Table 2 values are in range");
        let options = EngineOptions { threads: Some(1), workdir: None, mpi_ranks: None };
        let t0 = Instant::now();
        let outcome = virtual_tests::run_quietly("ut", "native", &options, &loaded.parameters, 1 + k as u64);
        let wall_s = t0.elapsed().as_secs_f64();
        let (props, in_gauge, curve) = match &outcome {
            Ok(o) => (
                PAPER.iter().map(|(p, _, _)| o.properties[*p]).chain([o.properties[EXTRA]]).collect(),
                o.properties["failure_in_gauge"],
                o.curve
                    .column("eng_strain")
                    .unwrap()
                    .into_iter()
                    .zip(o.curve.column("eng_stress_mpa").unwrap())
                    .collect(),
            ),
            Err(e) => {
                eprintln!("{rule} sample {k}: {e}");
                (vec![None; 4], None, vec![])
            }
        };
        let mut d = done.lock().unwrap();
        *d += 1;
        println!(
            "[{:>3}/{}] {rule:>15} #{k:<3} f_t {:>8} ε_p {:>8} E_s {:>8}  ({wall_s:.1} s, {:.0} s elapsed)",
            *d,
            jobs.len(),
            fmt(props[0]),
            fmt(props[1]),
            fmt(props[2]),
            started.elapsed().as_secs_f64()
        );
        std::io::stdout().flush().ok();
        Run { rule, sample: k, values, props, in_gauge, wall_s, curve }
    };
    let mut runs: Vec<Run> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let j = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        let Some(job) = jobs.get(j) else { break mine };
                        mine.push(run_one(job));
                    }
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    runs.sort_by_key(|r| (r.rule, r.sample));

    let mut csv = String::from("break_rule,sample");
    for (key, _, _) in TABLE_2 {
        csv.push_str(&format!(",{key}"));
    }
    csv.push_str(
        ",tensile_strength_mpa,peak_strain,secant_modulus_mpa,grip_strain_at_failure,failure_in_gauge,wall_time_s\n",
    );
    for r in &runs {
        csv.push_str(&format!("{},{}", r.rule, r.sample));
        for v in &r.values {
            csv.push_str(&format!(",{v:.6}"));
        }
        for p in r.props.iter().chain([&r.in_gauge]) {
            csv.push_str(&format!(",{}", p.map_or("".into(), |v| format!("{v:.6}"))));
        }
        csv.push_str(&format!(",{:.2}\n", r.wall_s));
    }
    std::fs::write(out.join("bulk_ranges.csv"), csv)?;

    let mut md = format!(
        "# Bulk-property ranges: {n} Latin-hypercube points, both readings of `sb_cut`\n\n\
         Generated by `cargo run --release --example bulk_property_ranges -- {n} {}` \
         (native engine, Table 2 ranges, Table 1 fixed, packing seed = sample + 1). \
         Per-run data: `bulk_ranges.csv`. Wall time {:.0} s on this machine.\n\n\
         | property | paper (PFC, 300 runs) | reading (a) γ·σ_t | reading (b) (1−γ)·σ_t |\n|---|---|---|---|\n",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    for (k, (name, lo, hi)) in PAPER.iter().enumerate() {
        let range = |rule: &str| {
            let v: Vec<f64> = runs.iter().filter(|r| r.rule == rule).filter_map(|r| r.props[k]).collect();
            let (a, b) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            format!("{a:.2} – {b:.2} ({} runs)", v.len())
        };
        md.push_str(&format!("| {name} | {lo} – {hi} | {} | {} |\n", range("gamma"), range("one_minus_gamma")));
    }
    let closeness = |rule: &str| -> f64 {
        PAPER
            .iter()
            .enumerate()
            .map(|(k, (_, lo, hi))| {
                let v: Vec<f64> = runs.iter().filter(|r| r.rule == rule).filter_map(|r| r.props[k]).collect();
                let (a, b) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                (a / lo).ln().abs() + (b / hi).ln().abs()
            })
            .sum()
    };
    let strain_at_failure = |rule: &str| {
        let v: Vec<f64> = runs.iter().filter(|r| r.rule == rule).filter_map(|r| r.props[3]).collect();
        let max = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        format!("max {max:.2}, {} of {} runs above 4.0", v.iter().filter(|&&x| x > 4.0).count(), v.len())
    };
    md.push_str(&format!(
        "| grip strain at failure | several specimens above 4.0 | {} | {} |\n\n\
         Distance from the paper's ranges, Σ over the three properties of |ln(ours/paper)| at both ends: \
         (a) {:.3}, (b) {:.3}.\n",
        strain_at_failure("gamma"),
        strain_at_failure("one_minus_gamma"),
        closeness("gamma"),
        closeness("one_minus_gamma")
    ));
    let tears_outside = |rule: &str| runs.iter().filter(|r| r.rule == rule && r.in_gauge == Some(0.0)).count();
    md.push_str(&format!(
        "\nRuns torn outside the extensometer gauge (their ε_p is unreliable, as the paper notes in §3.2): \
         (a) {}, (b) {}.\n",
        tears_outside("gamma"),
        tears_outside("one_minus_gamma")
    ));
    std::fs::write(out.join("bulk-property-ranges.md"), md)?;

    for rule in ["gamma", "one_minus_gamma"] {
        let series = runs
            .iter()
            .filter(|r| r.rule == rule && !r.curve.is_empty())
            .map(|r| plot::Series { label: String::new(), points: r.curve.clone() })
            .collect();
        plot::line_plot_svg(
            &out.join(format!("stress_strain_cloud_{rule}.svg")),
            &plot::LinePlot {
                title: &format!("UT virtual experiments, sb_break = {rule}"),
                x_label: "engineering strain (-)",
                y_label: "engineering stress (MPa)",
                series,
            },
        )?;
    }
    Ok(())
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.3}"))
}
