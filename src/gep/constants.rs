//! Constant optimisation: Levenberg–Marquardt on the numerical constants an
//! individual's trees actually use. The result is written back into the
//! genes (Lamarckian), so refined constants are inherited.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};

use super::chromosome::{Chromosome, Expressed};
use super::fitness::Scaling;
use super::karva::Scratch;
use super::symbols::{Function, Symbol};

/// Relative step of the forward-difference Jacobian.
const JACOBIAN_STEP: f64 = 1e-7;
/// LM iteration cap (the crate's patience, in multiples of parameter count).
const PATIENCE: usize = 20;

struct ConstantProblem<'a> {
    chromosome: Chromosome,
    expressed: &'a Expressed,
    /// (gene, constant index) of each parameter.
    slots: Vec<(usize, usize)>,
    columns: &'a [Vec<f64>],
    y: &'a [f64],
    linear_scaling: bool,
}

impl ConstantProblem<'_> {
    fn residuals_at(&self, chromosome: &Chromosome) -> Option<DVector<f64>> {
        let rows = self.y.len();
        let mut out = Vec::with_capacity(rows);
        self.expressed.evaluate_into(chromosome, self.columns, rows, &mut Scratch::default(), &mut out);
        let scaling = if self.linear_scaling { Scaling::fit(&out, self.y)? } else { Scaling::IDENTITY };
        let r: Vec<f64> = out.iter().zip(self.y).map(|(&f, &y)| scaling.apply(f) - y).collect();
        r.iter().all(|v| v.is_finite()).then(|| DVector::from_vec(r))
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for ConstantProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        for (&(g, k), &v) in self.slots.iter().zip(x.iter()) {
            self.chromosome.genes[g].constants[k] = v;
        }
    }

    fn params(&self) -> DVector<f64> {
        DVector::from_iterator(self.slots.len(), self.slots.iter().map(|&(g, k)| self.chromosome.genes[g].constants[k]))
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.residuals_at(&self.chromosome)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let base = self.residuals()?;
        let mut jacobian = DMatrix::zeros(base.len(), self.slots.len());
        let mut probe = self.chromosome.clone();
        for (j, &(g, k)) in self.slots.iter().enumerate() {
            let v = probe.genes[g].constants[k];
            let h = JACOBIAN_STEP * v.abs().max(1.0);
            probe.genes[g].constants[k] = v + h;
            let shifted = self.residuals_at(&probe)?;
            probe.genes[g].constants[k] = v;
            jacobian.set_column(j, &((shifted - &base) / h));
        }
        Some(jacobian)
    }
}

/// The constants the expressed trees read, as (gene, index) pairs.
fn used_constants(expressed: &Expressed) -> Vec<(usize, usize)> {
    let mut slots = Vec::new();
    for (g, tree) in expressed.trees.iter().enumerate() {
        for node in &tree.nodes {
            if let Symbol::Constant(c) = node {
                if !slots.contains(&(g, *c as usize)) {
                    slots.push((g, *c as usize));
                }
            }
        }
    }
    slots
}

/// Refines the used constants of `chromosome` to least squares on (columns, y).
/// Returns the refined chromosome only if it lowers the error.
pub fn optimise(
    chromosome: &Chromosome,
    linking: Function,
    columns: &[Vec<f64>],
    y: &[f64],
    linear_scaling: bool,
) -> Option<Chromosome> {
    let expressed = chromosome.express(linking);
    let slots = used_constants(&expressed);
    if slots.is_empty() {
        return None;
    }
    let problem =
        ConstantProblem { chromosome: chromosome.clone(), expressed: &expressed, slots, columns, y, linear_scaling };
    let before = problem.residuals()?.norm_squared();
    let (solved, _report) = LevenbergMarquardt::new().with_patience(PATIENCE).minimize(problem);
    let after = solved.residuals()?.norm_squared();
    (after < before).then_some(solved.chromosome)
}
