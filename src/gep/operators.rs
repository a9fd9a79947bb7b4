//! The genetic operators of GEP-RNC (Ferreira 2006, ch. 3 and 5), with her
//! default rates. Each keeps the head/tail structure intact, so every
//! offspring still decodes: the tail only ever receives terminals.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::chromosome::{Chromosome, Layout};

/// Transposon lengths Ferreira uses for IS and RIS.
const TRANSPOSON_LENGTHS: [usize; 3] = [1, 2, 3];

/// Operator rates: per position for mutation, per chromosome for the rest.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    pub mutation: f64,
    pub is_transposition: f64,
    pub ris_transposition: f64,
    pub gene_transposition: f64,
    pub one_point_recombination: f64,
    pub two_point_recombination: f64,
    pub gene_recombination: f64,
    pub dc_mutation: f64,
    pub dc_inversion: f64,
    pub dc_transposition: f64,
    pub constant_mutation: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Rates {
            mutation: 0.044,
            is_transposition: 0.1,
            ris_transposition: 0.1,
            gene_transposition: 0.1,
            one_point_recombination: 0.3,
            two_point_recombination: 0.3,
            gene_recombination: 0.1,
            dc_mutation: 0.044,
            dc_inversion: 0.1,
            dc_transposition: 0.1,
            constant_mutation: 0.01,
        }
    }
}

/// Point mutation: head positions may take any symbol, tail positions only terminals.
pub fn mutate(c: &mut Chromosome, layout: &Layout, rate: f64, rng: &mut ChaCha8Rng) {
    for gene in &mut c.genes {
        for p in 0..gene.symbols.len() {
            if rng.random_bool(rate) {
                gene.symbols[p] = layout.random_symbol_at(p, rng);
            }
        }
    }
}

/// Insertion-sequence transposition: a short run of symbols from anywhere in
/// the chromosome is copied into a gene's head after its root, pushing the
/// head's end off.
pub fn is_transposition(c: &mut Chromosome, layout: &Layout, rng: &mut ChaCha8Rng) {
    if layout.head < 2 {
        return;
    }
    let len = TRANSPOSON_LENGTHS[rng.random_range(0..TRANSPOSON_LENGTHS.len())];
    let source_gene = rng.random_range(0..c.genes.len());
    let gene_length = layout.gene_length();
    let start = rng.random_range(0..gene_length);
    let transposon: Vec<_> = c.genes[source_gene].symbols[start..(start + len).min(gene_length)].to_vec();
    let target = rng.random_range(0..c.genes.len());
    let at = rng.random_range(1..layout.head);
    insert_into_head(&mut c.genes[target].symbols, layout.head, at, &transposon);
}

/// Root transposition: a run starting at a function in the head becomes the gene's new root.
pub fn ris_transposition(c: &mut Chromosome, layout: &Layout, rng: &mut ChaCha8Rng) {
    let g = rng.random_range(0..c.genes.len());
    let symbols = &c.genes[g].symbols;
    let from = rng.random_range(0..layout.head);
    let Some(start) = (from..layout.head).find(|&p| symbols[p].arity() > 0) else { return };
    let len = TRANSPOSON_LENGTHS[rng.random_range(0..TRANSPOSON_LENGTHS.len())];
    let transposon: Vec<_> = symbols[start..(start + len).min(layout.head)].to_vec();
    insert_into_head(&mut c.genes[g].symbols, layout.head, 0, &transposon);
}

fn insert_into_head(
    symbols: &mut [crate::gep::symbols::Symbol],
    head: usize,
    at: usize,
    transposon: &[crate::gep::symbols::Symbol],
) {
    let mut new_head: Vec<_> = symbols[..at].to_vec();
    new_head.extend_from_slice(transposon);
    new_head.extend_from_slice(&symbols[at..head]);
    new_head.truncate(head);
    symbols[..head].copy_from_slice(&new_head);
}

/// Gene transposition: a whole gene (with its Dc and constants) moves to the front.
pub fn gene_transposition(c: &mut Chromosome, rng: &mut ChaCha8Rng) {
    if c.genes.len() < 2 {
        return;
    }
    let g = rng.random_range(1..c.genes.len());
    let gene = c.genes.remove(g);
    c.genes.insert(0, gene);
}

/// One-point recombination: the parents swap everything after a point.
pub fn one_point_recombination(a: &mut Chromosome, b: &mut Chromosome, layout: &Layout, rng: &mut ChaCha8Rng) {
    let point = rng.random_range(0..layout.genes * layout.gene_length());
    swap_from(a, b, layout, point);
}

/// Two-point recombination: the parents swap what lies between two points.
pub fn two_point_recombination(a: &mut Chromosome, b: &mut Chromosome, layout: &Layout, rng: &mut ChaCha8Rng) {
    let total = layout.genes * layout.gene_length();
    let (p, q) = (rng.random_range(0..total), rng.random_range(0..total));
    let (lo, hi) = (p.min(q), p.max(q));
    swap_from(a, b, layout, lo);
    swap_from(a, b, layout, hi);
}

/// Swaps every symbol at or after flat position `point`, and the Dc domains
/// and constants of the genes wholly after it.
fn swap_from(a: &mut Chromosome, b: &mut Chromosome, layout: &Layout, point: usize) {
    let gene_length = layout.gene_length();
    let (g, p) = (point / gene_length, point % gene_length);
    for k in g..layout.genes {
        let from = if k == g { p } else { 0 };
        let (ga, gb) = (&mut a.genes[k], &mut b.genes[k]);
        for i in from..gene_length {
            std::mem::swap(&mut ga.symbols[i], &mut gb.symbols[i]);
        }
        if k > g || p == 0 {
            std::mem::swap(&mut ga.dc, &mut gb.dc);
            std::mem::swap(&mut ga.constants, &mut gb.constants);
        }
    }
}

/// Gene recombination: the parents exchange one whole gene.
pub fn gene_recombination(a: &mut Chromosome, b: &mut Chromosome, rng: &mut ChaCha8Rng) {
    let g = rng.random_range(0..a.genes.len());
    std::mem::swap(&mut a.genes[g], &mut b.genes[g]);
}

/// The Dc-specific operators of GEP-RNC: point mutation of the Dc domain,
/// inversion of a stretch of it, transposition within it, and mutation of the
/// constants themselves.
pub fn mutate_constants(c: &mut Chromosome, layout: &Layout, rates: &Rates, rng: &mut ChaCha8Rng) {
    if layout.constants_per_gene == 0 {
        return;
    }
    for gene in &mut c.genes {
        for d in &mut gene.dc {
            if rng.random_bool(rates.dc_mutation) {
                *d = layout.random_dc(rng);
            }
        }
        let t = gene.dc.len();
        if t > 1 && rng.random_bool(rates.dc_inversion) {
            let (p, q) = (rng.random_range(0..t), rng.random_range(0..t));
            gene.dc[p.min(q)..=p.max(q)].reverse();
        }
        if t > 1 && rng.random_bool(rates.dc_transposition) {
            let len = TRANSPOSON_LENGTHS[rng.random_range(0..TRANSPOSON_LENGTHS.len())].min(t - 1);
            let start = rng.random_range(0..t - len + 1);
            let run: Vec<u16> = gene.dc[start..start + len].to_vec();
            let at = rng.random_range(0..t);
            let mut dc: Vec<u16> = gene.dc[..at].to_vec();
            dc.extend_from_slice(&run);
            dc.extend_from_slice(&gene.dc[at..]);
            dc.truncate(t);
            gene.dc = dc;
        }
        for k in &mut gene.constants {
            if rng.random_bool(rates.constant_mutation) {
                *k = layout.random_constant(rng);
            }
        }
    }
}
