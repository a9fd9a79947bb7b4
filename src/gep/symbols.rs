//! The GEP function set: the paper's Table 3 (+ − × / eˣ 10ˣ ln log₁₀ xⁱ √x 1/x
//! tanh atan), plus sin and cos for the Nguyen benchmarks. Every function is
//! protected: where it is undefined it returns NaN, and fitness treats a
//! non-finite prediction as a failed individual instead of poisoning the
//! population with infinities.

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Function {
    Add,
    Sub,
    Mul,
    Div,
    Exp,
    Pow10,
    Ln,
    Log10,
    /// xⁱ for a small integer power i ≥ 2.
    Pow(u8),
    Sqrt,
    Inv,
    Tanh,
    Atan,
    Sin,
    Cos,
}

/// Above this, eˣ and 10ˣ overflow the range any property lives in.
const MAX_EXPONENT: f64 = 50.0;

impl Function {
    pub fn arity(self) -> usize {
        match self {
            Function::Add | Function::Sub | Function::Mul | Function::Div => 2,
            _ => 1,
        }
    }

    pub fn name(self) -> String {
        match self {
            Function::Add => "+".into(),
            Function::Sub => "-".into(),
            Function::Mul => "*".into(),
            Function::Div => "/".into(),
            Function::Exp => "exp".into(),
            Function::Pow10 => "pow10".into(),
            Function::Ln => "ln".into(),
            Function::Log10 => "log10".into(),
            Function::Pow(i) => format!("pow{i}"),
            Function::Sqrt => "sqrt".into(),
            Function::Inv => "inv".into(),
            Function::Tanh => "tanh".into(),
            Function::Atan => "atan".into(),
            Function::Sin => "sin".into(),
            Function::Cos => "cos".into(),
        }
    }

    /// Protected evaluation: NaN where the function is undefined or overflows.
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Function::Add => a + b,
            Function::Sub => a - b,
            Function::Mul => a * b,
            Function::Div => {
                if b == 0.0 {
                    f64::NAN
                } else {
                    a / b
                }
            }
            Function::Exp => {
                if a > MAX_EXPONENT {
                    f64::NAN
                } else {
                    a.exp()
                }
            }
            Function::Pow10 => {
                if a > MAX_EXPONENT / std::f64::consts::LN_10 {
                    f64::NAN
                } else {
                    10f64.powf(a)
                }
            }
            Function::Ln => {
                if a > 0.0 {
                    a.ln()
                } else {
                    f64::NAN
                }
            }
            Function::Log10 => {
                if a > 0.0 {
                    a.log10()
                } else {
                    f64::NAN
                }
            }
            Function::Pow(i) => a.powi(i as i32),
            Function::Sqrt => {
                if a >= 0.0 {
                    a.sqrt()
                } else {
                    f64::NAN
                }
            }
            Function::Inv => {
                if a == 0.0 {
                    f64::NAN
                } else {
                    1.0 / a
                }
            }
            Function::Tanh => a.tanh(),
            Function::Atan => a.atan(),
            Function::Sin => a.sin(),
            Function::Cos => a.cos(),
        }
    }

    /// Parses a name as [`Function::name`] writes it (`+`, `pow3`, `tanh`, …).
    pub fn from_name(name: &str) -> Option<Function> {
        use Function::*;
        let fixed = [Add, Sub, Mul, Div, Exp, Pow10, Ln, Log10, Sqrt, Inv, Tanh, Atan, Sin, Cos];
        if let Some(f) = fixed.into_iter().find(|f| f.name() == name) {
            return Some(f);
        }
        let power: u8 = name.strip_prefix("pow")?.parse().ok()?;
        (power >= 2).then_some(Pow(power))
    }

    /// The paper's Table 3 set (xⁱ as x², x³, x⁴).
    pub fn paper_set() -> Vec<Function> {
        use Function::*;
        vec![Add, Sub, Mul, Div, Exp, Pow10, Ln, Log10, Pow(2), Pow(3), Pow(4), Sqrt, Inv, Tanh, Atan]
    }
}

/// One position of a gene: a function, an input variable, or the gene's
/// random numerical constant number `k` (GEP-RNC, through its Dc domain).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Symbol {
    Function(Function),
    Variable(u16),
    Constant(u16),
}

impl Symbol {
    pub fn arity(self) -> usize {
        match self {
            Symbol::Function(f) => f.arity(),
            _ => 0,
        }
    }
}
