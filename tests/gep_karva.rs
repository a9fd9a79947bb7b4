//! Karva decoding and protected evaluation (Ferreira 2001, §3).

use gepdem::gep::karva::{self, decode};
use gepdem::gep::symbols::{Function, Symbol};

use Function::*;

fn f(x: Function) -> Symbol {
    Symbol::Function(x)
}
fn var(k: u16) -> Symbol {
    Symbol::Variable(k)
}

#[test]
fn breadth_first_reading_builds_the_tree_ferreira_describes() {
    // Q*+-abcd in Ferreira's notation: sqrt((a + b) * (c − d)); the trailing symbols are unused tail.
    let gene = [f(Sqrt), f(Mul), f(Add), f(Sub), var(0), var(1), var(2), var(3), var(0), var(1)];
    let tree = decode(&gene).expect("valid gene");
    assert_eq!(tree.size(), 8);
    let columns = vec![vec![1.0, 2.0], vec![3.0, 0.5], vec![5.0, 4.0], vec![1.0, 3.5]];
    let y = tree.evaluate(&columns, &[]);
    for (r, &got) in y.iter().enumerate() {
        let (a, b, c, d) = (columns[0][r], columns[1][r], columns[2][r], columns[3][r]);
        let want = ((a + b) * (c - d)).sqrt();
        assert!((got - want).abs() < 1e-15, "row {r}: {got} vs {want}");
    }
}

#[test]
fn a_head_and_a_long_enough_tail_always_decode() {
    // Any head of functions followed by t = h(n_max − 1) + 1 terminals is a complete tree.
    for head in 1..10 {
        let tail = karva::tail_length(head, 2);
        let gene: Vec<Symbol> =
            std::iter::repeat(f(Add)).take(head).chain(std::iter::repeat(var(0)).take(tail)).collect();
        let tree = decode(&gene).expect("complete");
        assert_eq!(tree.size(), 2 * head + 1, "a full binary tree of {head} functions");
        // One terminal short of the tail is not enough for an all-binary head.
        assert!(decode(&gene[..gene.len() - 1]).is_none());
    }
}

#[test]
fn constants_come_from_the_genes_rnc_array() {
    let gene = [f(Mul), Symbol::Constant(1), var(0)];
    let y = decode(&gene).unwrap().evaluate(&[vec![2.0, -3.0]], &[10.0, 0.5]);
    assert_eq!(y, vec![1.0, -1.5]);
}

#[test]
fn undefined_operations_give_nan_not_infinity() {
    for (function, x, y) in [
        (Div, 1.0, 0.0),
        (Ln, -1.0, 0.0),
        (Log10, 0.0, 0.0),
        (Sqrt, -4.0, 0.0),
        (Inv, 0.0, 0.0),
        (Exp, 800.0, 0.0),
        (Pow10, 400.0, 0.0),
    ] {
        let v = function.apply(x, y);
        assert!(v.is_nan(), "{function:?}({x}, {y}) = {v}");
    }
    assert_eq!(Pow(3).apply(2.0, 0.0), 8.0);
    assert!((Atan.apply(1.0, 0.0) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    assert_eq!(Function::paper_set().len(), 15);
}
