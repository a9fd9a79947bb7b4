//! The eight Nguyen benchmark problems (Uy et al. 2011): 20 training points,
//! 200 fresh test points, the thorough preset with sin and cos added.
//! `cargo run --release --example nguyen [seconds per problem]`

use gepdem::gep::{self, fitness, symbols::Function, Data, FitProgress, Settings};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let seconds: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let mut recovered = 0;
    for (k, problem) in gepdem::gep::benchmarks::NGUYEN.iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(k as u64 + 1);
        let sample = |n: usize, rng: &mut ChaCha8Rng| {
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(problem.range.0..problem.range.1)).collect();
            let y = x.iter().map(|&v| (problem.formula)(v)).collect();
            Data { columns: vec![x], y }
        };
        let (train, test) = (sample(20, &mut rng), sample(200, &mut rng));
        let mut settings = Settings::preset("thorough").unwrap();
        settings.functions.extend([Function::Sin, Function::Cos]);
        settings.seconds = Some(seconds);
        let start = std::time::Instant::now();
        let report = gep::fit(&settings, &train, &train, &FitProgress::default()).expect("a model");
        let p = test.predict(&report.chosen.expression);
        let r2 = fitness::r_squared(&p, &test.y);
        let ok = r2 >= 0.9999;
        recovered += ok as usize;
        println!(
            "{:9} test R² {:.6}  {:5.1} s  gens {:?}  {}",
            problem.name,
            r2,
            start.elapsed().as_secs_f64(),
            report.generations,
            report.chosen.expression.render(gep::expr::Format::Text, &["x".into()])
        );
    }
    println!("{recovered}/8 at test R² ≥ 0.9999");
}
