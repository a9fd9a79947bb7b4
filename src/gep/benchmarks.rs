//! Standard symbolic-regression benchmark problems, for tests and benchmarks.

/// One single-input problem: y = formula(x) sampled uniformly on `range`.
pub struct Benchmark {
    pub name: &'static str,
    pub formula: fn(f64) -> f64,
    pub range: (f64, f64),
}

/// Nguyen-1 to Nguyen-8 (Uy et al., Genet. Program. Evolvable Mach. 12, 2011).
pub const NGUYEN: [Benchmark; 8] = [
    Benchmark { name: "Nguyen-1", formula: |x| x.powi(3) + x.powi(2) + x, range: (-1.0, 1.0) },
    Benchmark { name: "Nguyen-2", formula: |x| x.powi(4) + x.powi(3) + x.powi(2) + x, range: (-1.0, 1.0) },
    Benchmark { name: "Nguyen-3", formula: |x| (1..=5).map(|i| x.powi(i)).sum(), range: (-1.0, 1.0) },
    Benchmark { name: "Nguyen-4", formula: |x| (1..=6).map(|i| x.powi(i)).sum(), range: (-1.0, 1.0) },
    Benchmark { name: "Nguyen-5", formula: |x| (x * x).sin() * x.cos() - 1.0, range: (-1.0, 1.0) },
    Benchmark { name: "Nguyen-6", formula: |x| x.sin() + (x + x * x).sin(), range: (-1.0, 1.0) },
    Benchmark { name: "Nguyen-7", formula: |x| (x + 1.0).ln() + (x * x + 1.0).ln(), range: (0.0, 2.0) },
    Benchmark { name: "Nguyen-8", formula: |x| x.sqrt(), range: (0.0, 4.0) },
];
