//! A found model as a plain expression: built from a chromosome, simplified
//! algebraically, evaluated row by row (sensitivity, calibration), stored in
//! model.json, and exported as text, LaTeX, Python/numpy and Rust.

use serde::{Deserialize, Serialize};

use super::chromosome::Chromosome;
use super::fitness::Scaling;
use super::karva::Tree;
use super::symbols::{Function, Symbol};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expr {
    Const(f64),
    Var(usize),
    Call(Function, Vec<Expr>),
}

use Expr::{Call, Const, Var};

fn call1(f: Function, a: Expr) -> Expr {
    Call(f, vec![a])
}
fn call2(f: Function, a: Expr, b: Expr) -> Expr {
    Call(f, vec![a, b])
}

impl Expr {
    /// The linked genes of `chromosome`, then the linear scaling if any.
    pub fn from_chromosome(chromosome: &Chromosome, linking: Function, scaling: Scaling) -> Expr {
        let mut genes = chromosome.genes.iter().map(|g| from_tree(&g.tree(), 0, &g.constants));
        let first = genes.next().expect("a chromosome has a gene");
        let linked = genes.fold(first, |acc, g| call2(linking, acc, g));
        if scaling == Scaling::IDENTITY {
            linked
        } else {
            call2(Function::Add, Const(scaling.intercept), call2(Function::Mul, Const(scaling.slope), linked))
        }
    }

    pub fn evaluate(&self, x: &[f64]) -> f64 {
        match self {
            Const(c) => *c,
            Var(v) => x[*v],
            Call(f, args) => {
                let a = args[0].evaluate(x);
                let b = args.get(1).map_or(0.0, |e| e.evaluate(x));
                f.apply(a, b)
            }
        }
    }

    /// Node count: the complexity on the Pareto front.
    pub fn size(&self) -> usize {
        match self {
            Call(_, args) => 1 + args.iter().map(Expr::size).sum::<usize>(),
            _ => 1,
        }
    }

    /// Indices of the variables the expression uses, sorted.
    pub fn variables(&self) -> Vec<usize> {
        let mut out = Vec::new();
        self.collect_variables(&mut out);
        out.sort_unstable();
        out.dedup();
        out
    }

    fn collect_variables(&self, out: &mut Vec<usize>) {
        match self {
            Var(v) => out.push(*v),
            Call(_, args) => args.iter().for_each(|a| a.collect_variables(out)),
            Const(_) => {}
        }
    }
}

impl Expr {
    /// The k-th constant in depth-first order.
    pub fn constant(&self, k: usize) -> Option<f64> {
        let mut values = Vec::new();
        self.visit_constants(&mut |c| values.push(c));
        values.get(k).copied()
    }

    fn visit_constants(&self, f: &mut impl FnMut(f64)) {
        match self {
            Const(c) => f(*c),
            Call(_, args) => args.iter().for_each(|a| a.visit_constants(f)),
            Var(_) => {}
        }
    }

    /// A copy with the k-th constant (depth-first) set to `value`.
    pub fn with_constant(&self, k: usize, value: f64) -> Expr {
        fn walk(e: &Expr, k: usize, value: f64, seen: &mut usize) -> Expr {
            match e {
                Const(c) => {
                    *seen += 1;
                    Const(if *seen - 1 == k { value } else { *c })
                }
                Var(v) => Var(*v),
                Call(f, args) => Call(*f, args.iter().map(|a| walk(a, k, value, seen)).collect()),
            }
        }
        walk(self, k, value, &mut 0)
    }
}

fn from_tree(tree: &Tree, k: usize, constants: &[f64]) -> Expr {
    match tree.nodes[k] {
        Symbol::Variable(v) => Var(v as usize),
        Symbol::Constant(c) => Const(constants[c as usize]),
        Symbol::Function(f) => Call(f, tree.children[k].iter().map(|&c| from_tree(tree, c, constants)).collect()),
    }
}

// ---------------------------------------------------------------------------
// Simplification: constant folding, then sums and products brought to a
// canonical form (like terms and like factors merged), repeated to a fixpoint.

/// Passes of the rewrite before giving up on a fixpoint.
const MAX_SIMPLIFY_PASSES: usize = 12;

impl Expr {
    pub fn simplify(&self) -> Expr {
        let mut e = self.clone();
        for _ in 0..MAX_SIMPLIFY_PASSES {
            let next = simplify_once(&e);
            if next == e {
                break;
            }
            e = next;
        }
        e
    }
}

fn simplify_once(e: &Expr) -> Expr {
    let Call(f, args) = e else { return e.clone() };
    let args: Vec<Expr> = args.iter().map(simplify_once).collect();
    if let Some(values) =
        args.iter().map(|a| if let Const(c) = a { Some(*c) } else { None }).collect::<Option<Vec<_>>>()
    {
        let v = f.apply(values[0], values.get(1).copied().unwrap_or(0.0));
        if v.is_finite() {
            return Const(v);
        }
    }
    use Function::*;
    match (f, args.as_slice()) {
        (Add | Sub, _) => canonical_sum(&call_owned(*f, args)),
        (Mul | Div | Inv | Pow(_), _) => canonical_product(&call_owned(*f, args)),
        (Ln, [Call(Exp, a)]) | (Log10, [Call(Pow10, a)]) => a[0].clone(),
        _ => call_owned(*f, args),
    }
}

fn call_owned(f: Function, args: Vec<Expr>) -> Expr {
    Call(f, args)
}

/// Collects `e` as Σ coefficient·term; the constant part has term `None`.
fn sum_terms(e: &Expr, sign: f64, out: &mut Vec<(f64, Option<Expr>)>) {
    match e {
        Call(Function::Add, a) => {
            sum_terms(&a[0], sign, out);
            sum_terms(&a[1], sign, out);
        }
        Call(Function::Sub, a) => {
            sum_terms(&a[0], sign, out);
            sum_terms(&a[1], -sign, out);
        }
        Const(c) => push_term(out, sign * c, None),
        other => match split_coefficient(other) {
            // c·(a + b) distributes, so scaled sums merge with their neighbours.
            (c, Some(t @ Call(Function::Add | Function::Sub, _))) => sum_terms(&t, sign * c, out),
            (c, t) => push_term(out, sign * c, t),
        },
    }
}

fn push_term(out: &mut Vec<(f64, Option<Expr>)>, c: f64, term: Option<Expr>) {
    if let Some(slot) = out.iter_mut().find(|(_, t)| *t == term) {
        slot.0 += c;
    } else {
        out.push((c, term));
    }
}

/// Splits a product into its numeric factor and the rest.
fn split_coefficient(e: &Expr) -> (f64, Option<Expr>) {
    match e {
        Const(c) => (*c, None),
        Call(Function::Mul, a) => match (&a[0], &a[1]) {
            (Const(c), rest) | (rest, Const(c)) => {
                let (c2, r) = split_coefficient(rest);
                (c * c2, r)
            }
            _ => (1.0, Some(e.clone())),
        },
        _ => (1.0, Some(e.clone())),
    }
}

fn canonical_sum(e: &Expr) -> Expr {
    let mut terms = Vec::new();
    sum_terms(e, 1.0, &mut terms);
    let constant: f64 = terms.iter().filter(|(_, t)| t.is_none()).map(|(c, _)| c).sum();
    let mut out: Option<Expr> = None;
    for (c, t) in terms.into_iter().filter_map(|(c, t)| t.map(|t| (c, t))) {
        if c == 0.0 {
            continue;
        }
        let magnitude = if c.abs() == 1.0 { t } else { call2(Function::Mul, Const(c.abs()), t) };
        out = Some(match out {
            None if c < 0.0 => call2(Function::Mul, Const(-1.0), magnitude).pipe(|m| flatten_negative_one(m)),
            None => magnitude,
            Some(acc) if c < 0.0 => call2(Function::Sub, acc, magnitude),
            Some(acc) => call2(Function::Add, acc, magnitude),
        });
    }
    match out {
        None => Const(constant),
        Some(acc) if constant == 0.0 => acc,
        Some(acc) if constant < 0.0 => call2(Function::Sub, acc, Const(-constant)),
        Some(acc) => call2(Function::Add, acc, Const(constant)),
    }
}

/// −1·(c·t) reads better as (−c)·t.
fn flatten_negative_one(e: Expr) -> Expr {
    if let Call(Function::Mul, a) = &e {
        if let (Const(m), Call(Function::Mul, inner)) = (&a[0], &a[1]) {
            if let Const(c) = inner[0] {
                return call2(Function::Mul, Const(m * c), inner[1].clone());
            }
        }
    }
    e
}

trait Pipe: Sized {
    fn pipe<T>(self, f: impl FnOnce(Self) -> T) -> T {
        f(self)
    }
}
impl Pipe for Expr {}

/// Collects `e` as c·Π base^exponent.
fn product_factors(e: &Expr, exponent: i32, coefficient: &mut f64, out: &mut Vec<(Expr, i32)>) {
    match e {
        Const(c) => *coefficient *= c.powi(exponent),
        Call(Function::Mul, a) => {
            product_factors(&a[0], exponent, coefficient, out);
            product_factors(&a[1], exponent, coefficient, out);
        }
        Call(Function::Div, a) => {
            product_factors(&a[0], exponent, coefficient, out);
            product_factors(&a[1], -exponent, coefficient, out);
        }
        Call(Function::Inv, a) => product_factors(&a[0], -exponent, coefficient, out),
        Call(Function::Pow(i), a) => product_factors(&a[0], exponent * *i as i32, coefficient, out),
        other => {
            if let Some(slot) = out.iter_mut().find(|(b, _)| b == other) {
                slot.1 += exponent;
            } else {
                out.push((other.clone(), exponent));
            }
        }
    }
}

fn power(base: Expr, exponent: u32) -> Expr {
    match exponent {
        1 => base,
        n => call1(Function::Pow(n.min(u8::MAX as u32) as u8), base),
    }
}

fn canonical_product(e: &Expr) -> Expr {
    let mut coefficient = 1.0;
    let mut factors = Vec::new();
    product_factors(e, 1, &mut coefficient, &mut factors);
    if coefficient == 0.0 || !coefficient.is_finite() {
        return if coefficient == 0.0 { Const(0.0) } else { e.clone() };
    }
    let join = |list: Vec<Expr>| list.into_iter().reduce(|a, b| call2(Function::Mul, a, b));
    let numerator = join(factors.iter().filter(|(_, k)| *k > 0).map(|(b, k)| power(b.clone(), *k as u32)).collect());
    let denominator =
        join(factors.iter().filter(|(_, k)| *k < 0).map(|(b, k)| power(b.clone(), (-*k) as u32)).collect());
    let body = match (numerator, denominator) {
        (None, None) => return Const(coefficient),
        (Some(n), None) => n,
        (None, Some(d)) if coefficient != 1.0 => return call2(Function::Div, Const(coefficient), d),
        (None, Some(d)) => call1(Function::Inv, d),
        (Some(n), Some(d)) => call2(Function::Div, n, d),
    };
    if coefficient == 1.0 {
        body
    } else {
        call2(Function::Mul, Const(coefficient), body)
    }
}

// ---------------------------------------------------------------------------
// Exports.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Text,
    Latex,
    Python,
    Rust,
}

/// Binding strength, for parentheses: sums < products < powers and calls.
fn precedence(e: &Expr) -> u8 {
    match e {
        Call(Function::Add | Function::Sub, _) => 1,
        Call(Function::Mul | Function::Div, _) => 2,
        Const(c) if *c < 0.0 => 1,
        _ => 3,
    }
}

fn number(c: f64, format: Format) -> String {
    match format {
        Format::Python | Format::Rust => {
            let s = format!("{c:?}");
            if format == Format::Rust && !s.contains(['.', 'e', 'N', 'i']) {
                format!("{s}.0")
            } else {
                s
            }
        }
        Format::Text => format!("{}", significant(c)),
        Format::Latex => {
            let s = significant(c);
            match s.split_once('e') {
                Some((m, e)) => format!("{m} \\times 10^{{{}}}", e.trim_start_matches('+')),
                None => s,
            }
        }
    }
}

fn significant(c: f64) -> String {
    if c != 0.0 && (c.abs() < 1e-3 || c.abs() >= 1e5) {
        format!("{c:.5e}")
    } else {
        let s = format!("{c:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.into()
        }
    }
}

impl Expr {
    /// The expression in `format`, with variables named by `names`.
    pub fn render(&self, format: Format, names: &[String]) -> String {
        let child = |e: &Expr, min: u8| {
            let s = e.render(format, names);
            if precedence(e) < min {
                format!("({s})")
            } else {
                s
            }
        };
        let plain = |e: &Expr| e.render(format, names);
        use Format::*;
        use Function::*;
        match self {
            Const(c) => number(*c, format),
            Var(v) => match format {
                Latex => format!("\\mathit{{{}}}", names[*v].replace('_', "\\_")),
                _ => names[*v].clone(),
            },
            Call(f, a) => match (f, format) {
                (Add, _) => format!("{} + {}", child(&a[0], 1), child(&a[1], 1)),
                (Sub, _) => format!("{} - {}", child(&a[0], 1), child(&a[1], 2)),
                (Mul, Latex) => format!("{} \\, {}", child(&a[0], 2), child(&a[1], 2)),
                (Mul, _) => format!("{} * {}", child(&a[0], 2), child(&a[1], 3)),
                (Div, Latex) => format!("\\frac{{{}}}{{{}}}", plain(&a[0]), plain(&a[1])),
                (Div, _) => format!("{} / {}", child(&a[0], 2), child(&a[1], 3)),
                (Inv, Latex) => format!("\\frac{{1}}{{{}}}", plain(&a[0])),
                (Inv, Rust) => format!("1.0 / {}", child(&a[0], 3)),
                (Inv, _) => format!("1 / {}", child(&a[0], 3)),
                (Pow(i), Text) => format!("{}^{i}", child(&a[0], 3)),
                (Pow(i), Latex) => format!("{{{}}}^{{{i}}}", child(&a[0], 3)),
                (Pow(i), Python) => format!("{}**{i}", child(&a[0], 3)),
                (Pow(i), Rust) => format!("{}.powi({i})", child(&a[0], 3)),
                (Pow10, Text) => format!("10^({})", plain(&a[0])),
                (Pow10, Latex) => format!("10^{{{}}}", plain(&a[0])),
                (Pow10, Python) => format!("np.power(10.0, {})", plain(&a[0])),
                (Pow10, Rust) => format!("10f64.powf({})", plain(&a[0])),
                (Exp, Latex) => format!("e^{{{}}}", plain(&a[0])),
                (Sqrt, Latex) => format!("\\sqrt{{{}}}", plain(&a[0])),
                (_, Rust) => format!("{}.{}()", child(&a[0], 3), rust_method(*f)),
                (_, Python) => format!("np.{}({})", python_function(*f), plain(&a[0])),
                (_, Latex) => format!("{}\\left({}\\right)", latex_function(*f), plain(&a[0])),
                (_, Text) => format!("{}({})", f.name(), plain(&a[0])),
            },
        }
    }
}

fn rust_method(f: Function) -> &'static str {
    match f {
        Function::Exp => "exp",
        Function::Ln => "ln",
        Function::Log10 => "log10",
        Function::Sqrt => "sqrt",
        Function::Tanh => "tanh",
        Function::Atan => "atan",
        Function::Sin => "sin",
        Function::Cos => "cos",
        _ => unreachable!("binary functions and powers render as operators"),
    }
}

fn python_function(f: Function) -> &'static str {
    match f {
        Function::Ln => "log",
        Function::Atan => "arctan",
        other => rust_method(other),
    }
}

fn latex_function(f: Function) -> &'static str {
    match f {
        Function::Exp => "\\exp",
        Function::Ln => "\\ln",
        Function::Log10 => "\\log_{10}",
        Function::Tanh => "\\tanh",
        Function::Atan => "\\arctan",
        Function::Sin => "\\sin",
        Function::Cos => "\\cos",
        _ => unreachable!("handled with its own notation"),
    }
}

/// A whole source file for `format`: a function of the named inputs.
pub fn export(e: &Expr, format: Format, names: &[String], target: &str) -> String {
    let body = e.render(format, names);
    match format {
        Format::Text => format!("{target} = {body}\n"),
        Format::Latex => format!("{} = {body}\n", Var(0).render(Format::Latex, &[target.to_string()])),
        Format::Python => format!(
            "import numpy as np\n\n\ndef {target}({}):\n    \"\"\"gepdem GEP model; arguments may be numpy arrays.\"\"\"\n    return {body}\n",
            names.join(", ")
        ),
        Format::Rust => format!(
            "/// gepdem GEP model.\n#[allow(clippy::all)]\npub fn {target}({}) -> f64 {{\n    {body}\n}}\n",
            names.iter().map(|n| format!("{n}: f64")).collect::<Vec<_>>().join(", ")
        ),
    }
}
