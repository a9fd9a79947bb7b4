//! Multigenic chromosomes (Ferreira 2001; GEP-RNC, Ferreira 2006 ch. 5).
//! Each gene is a head of h functions or terminals, a tail of t = h(n_max−1)+1
//! terminals, a Dc domain of t constant indices and its own array of random
//! numerical constants. The genes' trees are joined by a linking function.

use rand::{Rng, RngExt};

use super::karva::{self, Scratch, Tree};
use super::symbols::{Function, Symbol};

/// What a gene may be built from, and how long its domains are.
#[derive(Clone, Debug)]
pub struct Layout {
    pub functions: Vec<Function>,
    pub variables: usize,
    pub head: usize,
    pub genes: usize,
    pub linking: Function,
    /// Random numerical constants per gene; 0 turns GEP-RNC off.
    pub constants_per_gene: usize,
    pub constant_range: (f64, f64),
}

impl Layout {
    pub fn tail(&self) -> usize {
        let max_arity = self.functions.iter().map(|f| f.arity()).max().unwrap_or(1);
        karva::tail_length(self.head, max_arity)
    }

    pub fn gene_length(&self) -> usize {
        self.head + self.tail()
    }

    /// Terminal set: the variables, and `?` (a constant drawn through Dc) when GEP-RNC is on.
    fn random_terminal(&self, rng: &mut impl Rng) -> Symbol {
        let n = self.variables + usize::from(self.constants_per_gene > 0);
        let k = rng.random_range(0..n);
        if k < self.variables {
            Symbol::Variable(k as u16)
        } else {
            Symbol::Constant(0)
        }
    }

    /// A head symbol: functions and terminals drawn with equal weight per symbol.
    pub fn random_head_symbol(&self, rng: &mut impl Rng) -> Symbol {
        let terminals = self.variables + usize::from(self.constants_per_gene > 0);
        let k = rng.random_range(0..self.functions.len() + terminals);
        if k < self.functions.len() {
            Symbol::Function(self.functions[k])
        } else {
            self.random_terminal(rng)
        }
    }

    pub fn random_symbol_at(&self, position: usize, rng: &mut impl Rng) -> Symbol {
        if position < self.head {
            self.random_head_symbol(rng)
        } else {
            self.random_terminal(rng)
        }
    }

    pub fn random_constant(&self, rng: &mut impl Rng) -> f64 {
        rng.random_range(self.constant_range.0..=self.constant_range.1)
    }

    pub fn random_dc(&self, rng: &mut impl Rng) -> u16 {
        rng.random_range(0..self.constants_per_gene.max(1)) as u16
    }

    pub fn random_gene(&self, rng: &mut impl Rng) -> Gene {
        let symbols = (0..self.gene_length()).map(|p| self.random_symbol_at(p, rng)).collect();
        let dc = (0..self.tail()).map(|_| self.random_dc(rng)).collect();
        let constants = (0..self.constants_per_gene).map(|_| self.random_constant(rng)).collect();
        Gene { symbols, dc, constants }
    }

    pub fn random_chromosome(&self, rng: &mut impl Rng) -> Chromosome {
        Chromosome { genes: (0..self.genes).map(|_| self.random_gene(rng)).collect() }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Gene {
    /// Head then tail, in Karva order.
    pub symbols: Vec<Symbol>,
    /// The Dc domain: the k-th `?` the tree reads takes `constants[dc[k]]`.
    pub dc: Vec<u16>,
    pub constants: Vec<f64>,
}

impl Gene {
    /// The expression tree, with each `?` resolved through Dc to its constant index.
    pub fn tree(&self) -> Tree {
        let mut tree = karva::decode(&self.symbols).expect("a head and tail of the right lengths always decode");
        let mut next = 0;
        for node in &mut tree.nodes {
            if let Symbol::Constant(c) = node {
                *c = self.dc.get(next).copied().unwrap_or(0);
                next += 1;
            }
        }
        tree
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Chromosome {
    pub genes: Vec<Gene>,
}

/// A chromosome read into trees once, for evaluating it many times.
pub struct Expressed {
    pub trees: Vec<Tree>,
    pub linking: Function,
}

impl Chromosome {
    pub fn express(&self, linking: Function) -> Expressed {
        Expressed { trees: self.genes.iter().map(Gene::tree).collect(), linking }
    }
}

impl Expressed {
    /// Values of the linked genes over the rows, written into `out`.
    pub fn evaluate_into(
        &self,
        chromosome: &Chromosome,
        columns: &[Vec<f64>],
        rows: usize,
        scratch: &mut Scratch,
        out: &mut Vec<f64>,
    ) {
        out.clear();
        for (g, tree) in self.trees.iter().enumerate() {
            let values = tree.evaluate_into(columns, &chromosome.genes[g].constants, rows, scratch);
            if g == 0 {
                out.extend_from_slice(values);
            } else {
                for (o, &v) in out.iter_mut().zip(values) {
                    *o = self.linking.apply(*o, v);
                }
            }
        }
    }

    /// Nodes in all genes' trees, counting the linking functions.
    pub fn size(&self) -> usize {
        self.trees.iter().map(Tree::size).sum::<usize>() + self.trees.len() - 1
    }
}
