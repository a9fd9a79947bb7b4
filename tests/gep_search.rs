//! The GEP engine: operators keep chromosomes valid, simplification and the
//! exports agree with evaluation, and the search recovers the Nguyen
//! benchmark formulas.

use gepdem::gep::benchmarks::NGUYEN;
use gepdem::gep::chromosome::Layout;
use gepdem::gep::expr::{Expr, Format};
use gepdem::gep::operators::{self, Rates};
use gepdem::gep::symbols::{Function, Symbol};
use gepdem::gep::{self, fitness, Data, FitProgress, Settings};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn layout() -> Layout {
    Layout {
        functions: Function::paper_set(),
        variables: 3,
        head: 8,
        genes: 3,
        linking: Function::Add,
        constants_per_gene: 10,
        constant_range: (-10.0, 10.0),
    }
}

#[test]
fn every_operator_keeps_the_tail_terminal_and_the_genes_decodable() {
    let layout = layout();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let rates = Rates::default();
    let mut a = layout.random_chromosome(&mut rng);
    let mut b = layout.random_chromosome(&mut rng);
    for _ in 0..5000 {
        operators::mutate(&mut a, &layout, 0.2, &mut rng);
        operators::is_transposition(&mut a, &layout, &mut rng);
        operators::ris_transposition(&mut b, &layout, &mut rng);
        operators::gene_transposition(&mut a, &mut rng);
        operators::one_point_recombination(&mut a, &mut b, &layout, &mut rng);
        operators::two_point_recombination(&mut a, &mut b, &layout, &mut rng);
        operators::gene_recombination(&mut a, &mut b, &mut rng);
        operators::mutate_constants(
            &mut b,
            &layout,
            &Rates { dc_mutation: 0.5, constant_mutation: 0.5, ..rates.clone() },
            &mut rng,
        );
        for c in [&a, &b] {
            assert_eq!(c.genes.len(), 3);
            for g in &c.genes {
                assert_eq!(g.symbols.len(), layout.gene_length());
                assert_eq!(g.dc.len(), layout.tail());
                assert!(g.symbols[layout.head..].iter().all(|s| s.arity() == 0), "a function in the tail");
                assert!(g.dc.iter().all(|&d| (d as usize) < layout.constants_per_gene));
                let tree = g.tree();
                assert!(tree.size() <= layout.gene_length());
            }
        }
    }
}

#[test]
fn constants_are_read_through_the_dc_domain_in_order() {
    let layout = Layout { variables: 1, head: 2, genes: 1, ..layout() };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut c = layout.random_chromosome(&mut rng);
    let g = &mut c.genes[0];
    // (? + ?) with Dc = [3, 1]: constants[3] + constants[1].
    g.symbols[..3].copy_from_slice(&[Symbol::Function(Function::Add), Symbol::Constant(0), Symbol::Constant(0)]);
    g.dc[..2].copy_from_slice(&[3, 1]);
    let want = g.constants[3] + g.constants[1];
    let e = Expr::from_chromosome(&c, Function::Add, fitness::Scaling::IDENTITY);
    assert!((e.evaluate(&[0.0]) - want).abs() < 1e-12);
}

fn x() -> Expr {
    Expr::Var(0)
}
fn call(f: Function, args: Vec<Expr>) -> Expr {
    Expr::Call(f, args)
}

#[test]
fn simplification_merges_like_terms_and_factors_without_changing_values() {
    use Function::*;
    let cases = [
        // x·x + x·x − 0 → 2·x²
        (
            call(Sub, vec![call(Add, vec![call(Mul, vec![x(), x()]), call(Mul, vec![x(), x()])]), Expr::Const(0.0)]),
            "2 * x^2",
        ),
        // (x + 0)·1 → x
        (call(Mul, vec![call(Add, vec![x(), Expr::Const(0.0)]), Expr::Const(1.0)]), "x"),
        // x³/x → x²
        (call(Div, vec![call(Pow(3), vec![x()]), x()]), "x^2"),
        // 3·(x − x) + ln(e^x) → x
        (
            call(
                Add,
                vec![
                    call(Mul, vec![Expr::Const(3.0), call(Sub, vec![x(), x()])]),
                    call(Ln, vec![call(Exp, vec![x()])]),
                ],
            ),
            "x",
        ),
        // 2 + 3 → 5
        (call(Add, vec![Expr::Const(2.0), Expr::Const(3.0)]), "5"),
    ];
    let names = ["x".to_string()];
    for (e, want) in cases {
        let s = e.simplify();
        assert_eq!(s.render(Format::Text, &names), want, "simplifying {e:?}");
        for v in [0.3, 1.7, 2.5] {
            let (a, b) = (e.evaluate(&[v]), s.evaluate(&[v]));
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} vs {b}");
        }
        assert!(s.size() <= e.size());
    }
}

#[test]
fn exports_render_each_language_and_the_python_one_evaluates_to_the_model() {
    use Function::*;
    // 2.5·x² + sqrt(y)/tanh(x) − 10^(y)
    let e = call(
        Sub,
        vec![
            call(
                Add,
                vec![
                    call(Mul, vec![Expr::Const(2.5), call(Pow(2), vec![x()])]),
                    call(Div, vec![call(Sqrt, vec![Expr::Var(1)]), call(Tanh, vec![x()])]),
                ],
            ),
            call(Pow10, vec![Expr::Var(1)]),
        ],
    );
    let names = ["x".to_string(), "y".to_string()];
    assert_eq!(e.render(Format::Text, &names), "2.5 * x^2 + sqrt(y) / tanh(x) - 10^(y)");
    assert_eq!(e.render(Format::Rust, &names), "2.5 * x.powi(2) + y.sqrt() / x.tanh() - 10f64.powf(y)");
    assert_eq!(e.render(Format::Python, &names), "2.5 * x**2 + np.sqrt(y) / np.tanh(x) - np.power(10.0, y)");
    assert_eq!(
        e.render(Format::Latex, &names),
        "2.5 \\, {\\mathit{x}}^{2} + \\frac{\\sqrt{\\mathit{y}}}{\\tanh\\left(\\mathit{x}\\right)} - 10^{\\mathit{y}}"
    );
    let source = gepdem::gep::expr::export(&e, Format::Python, &names, "model");
    let script = format!("{source}\nprint(repr(float(model(0.7, 1.3))))\n");
    let out = std::process::Command::new("/usr/bin/python3").arg("-c").arg(&script).output().expect("python3 runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let got: f64 = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap();
    let want = e.evaluate(&[0.7, 1.3]);
    assert!((got - want).abs() <= 1e-12 * want.abs(), "python {got} vs {want}");
}

/// Nguyen 1–8 (Uy et al. 2011): 20 training points, 200 fresh test points,
/// the thorough preset with sin and cos. The acceptance is 6 of 8 at test
/// R² ≥ 0.9999; runs stop on a generation cap, so the outcome does not depend
/// on this machine's speed (`cargo run --release --example nguyen` times it).
#[test]
fn the_search_recovers_at_least_six_of_the_eight_nguyen_problems() {
    let mut passed = Vec::new();
    for (k, problem) in NGUYEN.iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(k as u64 + 1);
        let mut sample = |n: usize| {
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(problem.range.0..problem.range.1)).collect();
            let y = x.iter().map(|&v| (problem.formula)(v)).collect();
            Data { columns: vec![x], y }
        };
        let (train, test) = (sample(20), sample(200));
        let mut settings = Settings::preset("thorough").unwrap();
        settings.functions.extend([Function::Sin, Function::Cos]);
        settings.generations = 2500;
        let report = gep::fit(&settings, &train, &train, &FitProgress::default()).expect("a finite model");
        let r2 = fitness::r_squared(&test.predict(&report.chosen.expression), &test.y);
        eprintln!("{}: test R² {r2:.7} {}", problem.name, report.chosen.expression.render(Format::Text, &["x".into()]));
        if r2 >= 0.9999 {
            passed.push(problem.name);
        }
    }
    assert!(passed.len() >= 6, "only {passed:?} reached test R² ≥ 0.9999");
}
