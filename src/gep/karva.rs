//! Karva notation (Ferreira): a gene's symbols are read breadth first into an
//! expression tree. A head of h symbols and a tail of t = h·(n_max − 1) + 1
//! terminals guarantee every gene decodes to a complete tree.

use super::symbols::Symbol;

/// The expression tree of one gene, as the prefix of its symbols that the
/// breadth-first reading uses, with each node's children.
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    pub nodes: Vec<Symbol>,
    /// children[k] lists the indices of node k's arguments, in order.
    pub children: Vec<Vec<usize>>,
}

/// Tail length for head length `head` and largest arity `max_arity`.
pub fn tail_length(head: usize, max_arity: usize) -> usize {
    head * (max_arity.max(1) - 1) + 1
}

/// Decodes a gene's K-expression; `None` if the symbols run out first (an invalid gene).
pub fn decode(symbols: &[Symbol]) -> Option<Tree> {
    let mut children = Vec::new();
    let mut used = 1;
    let mut k = 0;
    while k < used {
        let arity = symbols.get(k)?.arity();
        if used + arity > symbols.len() {
            return None;
        }
        children.push((used..used + arity).collect());
        used += arity;
        k += 1;
    }
    Some(Tree { nodes: symbols[..used].to_vec(), children })
}

impl Tree {
    /// Evaluates the tree on every row at once. `columns[v]` holds input v over
    /// the rows, `constants` the values its `Constant` nodes index.
    pub fn evaluate(&self, columns: &[Vec<f64>], constants: &[f64]) -> Vec<f64> {
        let rows = columns.first().map_or(1, Vec::len);
        let mut scratch = Scratch::default();
        self.evaluate_into(columns, constants, rows, &mut scratch).to_vec()
    }

    /// Evaluation without allocation once `scratch` has grown: Karva order puts
    /// every child after its parent, so one sweep from the last node back to
    /// the root sees each node's arguments already computed.
    pub fn evaluate_into<'s>(
        &self,
        columns: &[Vec<f64>],
        constants: &[f64],
        rows: usize,
        scratch: &'s mut Scratch,
    ) -> &'s [f64] {
        let n = self.nodes.len();
        scratch.ensure(n, rows);
        for k in (0..n).rev() {
            let (before, rest) = scratch.buffers.split_at_mut(k + 1);
            let out = &mut before[k][..rows];
            match self.nodes[k] {
                Symbol::Variable(v) => out.copy_from_slice(&columns[v as usize][..rows]),
                Symbol::Constant(c) => out.fill(constants[c as usize]),
                Symbol::Function(f) => {
                    let args = &self.children[k];
                    let a = &rest[args[0] - k - 1][..rows];
                    if args.len() == 1 {
                        for (o, &x) in out.iter_mut().zip(a) {
                            *o = f.apply(x, 0.0);
                        }
                    } else {
                        let b = &rest[args[1] - k - 1][..rows];
                        for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
                            *o = f.apply(x, y);
                        }
                    }
                }
            }
        }
        &scratch.buffers[0][..rows]
    }

    /// Number of nodes: the complexity measure of the Pareto front.
    pub fn size(&self) -> usize {
        self.nodes.len()
    }
}

/// Reusable per-node buffers for [`Tree::evaluate_into`].
#[derive(Default)]
pub struct Scratch {
    buffers: Vec<Vec<f64>>,
}

impl Scratch {
    fn ensure(&mut self, nodes: usize, rows: usize) {
        if self.buffers.len() < nodes {
            self.buffers.resize_with(nodes, Vec::new);
        }
        for b in &mut self.buffers[..nodes] {
            if b.len() < rows {
                b.resize(rows, 0.0);
            }
        }
    }
}
