//! Helpers shared by the network tests: the kinds of height field and node set every algorithm
//! must agree on, and the real micrographs.

#![allow(dead_code)]

use ndarray::Array2;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::graph::Csr;
use semvis_visibility::network::Terrain;
use semvis_visibility::nodes::{self, Node};
use semvis_visibility::Criterion;
use std::path::PathBuf;

/// The kinds of height field the algorithms must agree on.
#[derive(Debug, Clone, Copy)]
pub enum FieldKind {
    /// i.i.d. 8-bit values.
    Iid8,
    /// i.i.d. values 0..4: terraces, plateaus and many exact ties.
    Terraced,
    /// i.i.d. 16-bit values.
    Iid16,
    /// Non-integer floats of mixed magnitude (the filtered exact arithmetic).
    Float,
    /// A fractional Brownian surface, H = 0.7 (smooth, long sight lines).
    Fbm,
}

pub fn field(kind: FieldKind, rows: usize, cols: usize, seed: u64) -> Array2<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    match kind {
        FieldKind::Iid8 => Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..256) as f32),
        FieldKind::Terraced => Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..4) as f32),
        FieldKind::Iid16 => Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..65536) as f32),
        FieldKind::Float => Array2::from_shape_fn((rows, cols), |_| {
            rng.gen_range(-1.0f32..1.0) * 10f32.powi(rng.gen_range(-3..2))
        }),
        FieldKind::Fbm => {
            let z = semvis_image::synth::fbm_surface(rows.max(2), cols.max(2), 0.7, seed);
            z.slice(ndarray::s![..rows, ..cols]).to_owned()
        }
    }
}

/// The node sets: every kind `NodeSpec` builds, plus the border and a plateau.
pub fn node_set(which: u8, z: &Array2<f32>, seed: u64) -> Vec<Node> {
    let (rows, cols) = z.dim();
    match which % 6 {
        0 => nodes::all(rows, cols).unwrap(),
        1 => nodes::random(rows, cols, (rows * cols / 3).max(2).min(rows * cols), seed).unwrap(),
        2 => nodes::lattice(rows, cols, rows.min(3) as u32, cols.min(4) as u32).unwrap(),
        3 => nodes::extrema(z),
        4 => {
            // The border, clockwise.
            let mut v: Vec<Node> = Vec::new();
            for r in 0..rows as u32 {
                for c in 0..cols as u32 {
                    if r == 0 || c == 0 || r + 1 == rows as u32 || c + 1 == cols as u32 {
                        v.push((r, c));
                    }
                }
            }
            v
        }
        _ => {
            // Every cell of the most common height (a plateau on terraced fields) and a few others.
            let mut v: Vec<Node> = Vec::new();
            let h = z[[rows / 2, cols / 2]];
            for r in 0..rows as u32 {
                for c in 0..cols as u32 {
                    if z[[r as usize, c as usize]] == h || (r + c) % 5 == 0 {
                        v.push((r, c));
                    }
                }
            }
            v
        }
    }
}

pub fn kind_strategy() -> impl Strategy<Value = FieldKind> {
    prop_oneof![
        Just(FieldKind::Iid8),
        Just(FieldKind::Terraced),
        Just(FieldKind::Iid16),
        Just(FieldKind::Float),
        Just(FieldKind::Fbm),
    ]
}

/// The folder of the real SEM files: `SEMVIS_SEM_DIR` if set, else `../shared/data/sem` beside the
/// repository (this crate's manifest folder is `crates/semvis-visibility`).
pub fn sem(name: &str) -> Option<PathBuf> {
    let dir = match std::env::var_os("SEMVIS_SEM_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sem"),
    };
    let p = dir.join(name);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (real SEM files live in ../shared/data/sem, or where \
             SEMVIS_SEM_DIR says)",
            p.display()
        );
        None
    }
}

/// Panics naming a few missing and extra edges when `got` differs from `expected` (the pairwise
/// walk's network); `what` says which case.
pub fn assert_same_edges(expected: &Csr, got: &Csr, what: &str) {
    if expected != got {
        let p: Vec<_> = expected.edges().collect();
        let l: Vec<_> = got.edges().collect();
        let missing: Vec<_> = p.iter().filter(|e| !l.contains(e)).take(5).collect();
        let extra: Vec<_> = l.iter().filter(|e| !p.contains(e)).take(5).collect();
        panic!("{what}: misses {missing:?} and adds {extra:?}");
    }
}

/// Every pair of `pick` joined in `g` exactly when `t.line_of_sight` says so.
pub fn assert_pairs_by_line_of_sight(
    g: &Csr,
    t: &Terrain,
    pick: &[Node],
    c: Criterion,
    what: &str,
) {
    for u in 0..pick.len() as u32 {
        for v in u + 1..pick.len() as u32 {
            assert_eq!(
                g.has_edge(u, v),
                t.line_of_sight(pick[u as usize], pick[v as usize], c),
                "{what} {c:?}: nodes {:?} and {:?}",
                pick[u as usize],
                pick[v as usize]
            );
        }
    }
}
