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
    /// the rows, `constants` the gene's numerical constants.
    pub fn evaluate(&self, columns: &[Vec<f64>], constants: &[f64]) -> Vec<f64> {
        let rows = columns.first().map_or(1, Vec::len);
        self.evaluate_node(0, columns, constants, rows)
    }

    fn evaluate_node(&self, k: usize, columns: &[Vec<f64>], constants: &[f64], rows: usize) -> Vec<f64> {
        match self.nodes[k] {
            Symbol::Variable(v) => columns[v as usize].clone(),
            Symbol::Constant(c) => vec![constants[c as usize]; rows],
            Symbol::Function(f) => {
                let args: Vec<Vec<f64>> =
                    self.children[k].iter().map(|&c| self.evaluate_node(c, columns, constants, rows)).collect();
                match args.as_slice() {
                    [a] => a.iter().map(|&x| f.apply(x, 0.0)).collect(),
                    [a, b] => a.iter().zip(b).map(|(&x, &y)| f.apply(x, y)).collect(),
                    _ => unreachable!("functions take one or two arguments"),
                }
            }
        }
    }

    /// Number of nodes: the complexity measure of the Pareto front.
    pub fn size(&self) -> usize {
        self.nodes.len()
    }
}
