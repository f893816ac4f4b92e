//! Node sets of the 3D visibility network: which grid points become vertices.
//!
//! Every node is a grid point `(row, col)` of the height field (row = y, column = x). The node id used
//! in every network and output is the position in the node list returned here.

use crate::VisibilityError;
use ndarray::ArrayView2;
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;
use std::str::FromStr;

/// A grid point `(row, col)`, i.e. `(y, x)` in pixels.
pub type Node = (u32, u32);

/// The strict local extrema of a height field.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Extrema {
    /// Strict local maxima `(row, col)`, row-major order.
    pub maxima: Vec<(u32, u32)>,
    /// Strict local minima `(row, col)`, row-major order.
    pub minima: Vec<(u32, u32)>,
}

/// The strict local extrema of `z`: a pixel is a strict local maximum (minimum) if it is interior
/// (not on the border) and strictly higher (lower) than all 8 neighbours. Equal neighbours disqualify,
/// so plateaus of an 8-bit micrograph contribute nothing. Both lists are row-major.
pub fn strict_local_extrema<'a>(z: impl Into<ArrayView2<'a, f32>>) -> Extrema {
    let z: ArrayView2<'a, f32> = z.into();
    let (rows, cols) = z.dim();
    let mut out = Extrema::default();
    if rows < 3 || cols < 3 {
        return out;
    }
    for r in 1..rows - 1 {
        for c in 1..cols - 1 {
            let h = z[[r, c]];
            let (mut above_all, mut below_all) = (true, true);
            for dr in 0..3 {
                for dc in 0..3 {
                    if dr == 1 && dc == 1 {
                        continue;
                    }
                    let n = z[[r + dr - 1, c + dc - 1]];
                    above_all &= h > n;
                    below_all &= h < n;
                }
            }
            if above_all {
                out.maxima.push((r as u32, c as u32));
            } else if below_all {
                out.minima.push((r as u32, c as u32));
            }
        }
    }
    out
}

/// Which grid points are the network's nodes (the CLI's `--nodes` value).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeSpec {
    /// Every grid point, row-major (id = row * cols + col).
    All,
    /// `rows x cols` evenly spaced grid points spanning the field, row-major.
    Lattice {
        /// Number of lattice rows.
        rows: u32,
        /// Number of lattice columns.
        cols: u32,
    },
    /// `count` distinct grid points drawn uniformly with a seeded ChaCha8 generator, sorted row-major.
    Random {
        /// Number of points.
        count: usize,
    },
    /// The strict local extrema: maxima (row-major), then minima (row-major).
    Extrema,
}

impl FromStr for NodeSpec {
    type Err = VisibilityError;

    /// Parses `all`, `lattice:RxC`, `random:N` or `extrema`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |reason: &str| VisibilityError::BadNodeSpec {
            spec: s.to_string(),
            reason: reason.to_string(),
        };
        let t = s.trim();
        if t == "all" {
            return Ok(NodeSpec::All);
        }
        if t == "extrema" {
            return Ok(NodeSpec::Extrema);
        }
        if let Some(rest) = t.strip_prefix("lattice:") {
            let (r, c) = rest
                .split_once(['x', 'X'])
                .ok_or_else(|| bad("lattice needs RxC, e.g. lattice:64x64"))?;
            let rows: u32 = r
                .trim()
                .parse()
                .map_err(|_| bad("lattice rows is not a positive integer"))?;
            let cols: u32 = c
                .trim()
                .parse()
                .map_err(|_| bad("lattice columns is not a positive integer"))?;
            if rows == 0 || cols == 0 {
                return Err(bad("lattice sides must be at least 1"));
            }
            return Ok(NodeSpec::Lattice { rows, cols });
        }
        if let Some(rest) = t.strip_prefix("random:") {
            let count: usize = rest
                .trim()
                .parse()
                .map_err(|_| bad("random:N needs a positive integer N"))?;
            if count == 0 {
                return Err(bad("random:N needs N >= 1"));
            }
            return Ok(NodeSpec::Random { count });
        }
        Err(bad("unknown kind"))
    }
}

impl std::fmt::Display for NodeSpec {
    /// The text [`NodeSpec::from_str`] parses: `all`, `lattice:RxC`, `random:N`, `extrema`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NodeSpec::All => f.write_str("all"),
            NodeSpec::Lattice { rows, cols } => write!(f, "lattice:{rows}x{cols}"),
            NodeSpec::Random { count } => write!(f, "random:{count}"),
            NodeSpec::Extrema => f.write_str("extrema"),
        }
    }
}

impl NodeSpec {
    /// The node list of this spec over the field `z`; `seed` is used by `Random` only.
    pub fn build<'a>(
        &self,
        z: impl Into<ArrayView2<'a, f32>>,
        seed: u64,
    ) -> Result<Vec<Node>, VisibilityError> {
        let z: ArrayView2<'a, f32> = z.into();
        let (rows, cols) = z.dim();
        match *self {
            NodeSpec::All => all(rows, cols),
            NodeSpec::Lattice { rows: r, cols: c } => lattice(rows, cols, r, c),
            NodeSpec::Random { count } => random(rows, cols, count, seed),
            NodeSpec::Extrema => Ok(extrema(z)),
        }
    }
}

fn check_size(rows: usize, cols: usize) -> Result<(), VisibilityError> {
    if rows > 1 << 24 || cols > 1 << 24 || rows.saturating_mul(cols) > 1 << 31 {
        return Err(VisibilityError::TooLarge { rows, cols });
    }
    Ok(())
}

/// Every grid point of a `rows x cols` field, row-major (id = row * cols + col).
pub fn all(rows: usize, cols: usize) -> Result<Vec<Node>, VisibilityError> {
    check_size(rows, cols)?;
    Ok((0..rows as u32)
        .flat_map(|r| (0..cols as u32).map(move |c| (r, c)))
        .collect())
}

/// `lr x lc` evenly spaced grid points of a `rows x cols` field, row-major: lattice row `i` is grid
/// row `floor(i (rows - 1) / (lr - 1))` (the middle row when `lr == 1`), likewise for columns, so the
/// lattice spans the field from edge to edge.
pub fn lattice(rows: usize, cols: usize, lr: u32, lc: u32) -> Result<Vec<Node>, VisibilityError> {
    check_size(rows, cols)?;
    if lr == 0 || lc == 0 || lr as usize > rows || lc as usize > cols {
        return Err(VisibilityError::NodesDoNotFit {
            rows,
            cols,
            reason: format!(
                "a {lr}x{lc} lattice needs between 1 and {rows}x{cols} points per side"
            ),
        });
    }
    let pos = |i: u32, n: u32, len: usize| -> u32 {
        if n == 1 {
            ((len - 1) / 2) as u32
        } else {
            (i as u64 * (len as u64 - 1) / (n as u64 - 1)) as u32
        }
    };
    Ok((0..lr)
        .flat_map(|i| (0..lc).map(move |j| (pos(i, lr, rows), pos(j, lc, cols))))
        .collect())
}

/// `count` distinct grid points drawn uniformly without replacement by a ChaCha8 generator seeded with
/// `seed`, returned sorted row-major (for cache-friendly line-of-sight tests).
pub fn random(
    rows: usize,
    cols: usize,
    count: usize,
    seed: u64,
) -> Result<Vec<Node>, VisibilityError> {
    check_size(rows, cols)?;
    let total = rows * cols;
    if count > total {
        return Err(VisibilityError::NodesDoNotFit {
            rows,
            cols,
            reason: format!("random:{count} asks for more points than the field's {total}"),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ids: Vec<usize> = if count * 2 > total {
        // Dense: partial Fisher-Yates over all ids.
        let mut v: Vec<usize> = (0..total).collect();
        for i in 0..count {
            let j = rng.gen_range(i..total);
            v.swap(i, j);
        }
        v.truncate(count);
        v
    } else {
        let mut seen = HashSet::with_capacity(count * 2);
        let mut v = Vec::with_capacity(count);
        while v.len() < count {
            let id = rng.gen_range(0..total);
            if seen.insert(id) {
                v.push(id);
            }
        }
        v
    };
    ids.sort_unstable();
    Ok(ids
        .into_iter()
        .map(|id| ((id / cols) as u32, (id % cols) as u32))
        .collect())
}

/// The strict local extrema of `z` as a node list: maxima (row-major), then minima (row-major).
pub fn extrema<'a>(z: impl Into<ArrayView2<'a, f32>>) -> Vec<Node> {
    let e = strict_local_extrema(z);
    let mut v = e.maxima;
    v.extend(e.minima);
    v
}

/// Checks a user-given node list (e.g. from `--nodes-npy`) against the field: every node inside the
/// grid and no node twice.
pub fn validate(nodes: &[Node], rows: usize, cols: usize) -> Result<(), VisibilityError> {
    check_size(rows, cols)?;
    let mut seen = HashSet::with_capacity(nodes.len());
    for (i, &(r, c)) in nodes.iter().enumerate() {
        if r as usize >= rows || c as usize >= cols {
            return Err(VisibilityError::NodesDoNotFit {
                rows,
                cols,
                reason: format!("node {i} = (row {r}, col {c}) lies outside the grid"),
            });
        }
        if !seen.insert((r, c)) {
            return Err(VisibilityError::NodesDoNotFit {
                rows,
                cols,
                reason: format!("node {i} = (row {r}, col {c}) appears twice"),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn extrema_of_a_hand_made_field() {
        // One peak at (1,1), one pit at (2,3); a plateau pair at (3,1),(3,2) counts for nothing.
        let z = Array2::from_shape_vec(
            (5, 5),
            vec![
                1., 1., 1., 1., 1., //
                1., 9., 1., 5., 5., //
                1., 1., 5., 0., 5., //
                1., 7., 7., 5., 5., //
                1., 1., 1., 1., 1.,
            ],
        )
        .unwrap();
        let e = strict_local_extrema(&z);
        assert_eq!(e.maxima, vec![(1, 1)]);
        assert_eq!(e.minima, vec![(2, 3)]);
    }

    #[test]
    fn parse_specs() {
        assert_eq!("all".parse::<NodeSpec>().unwrap(), NodeSpec::All);
        assert_eq!("extrema".parse::<NodeSpec>().unwrap(), NodeSpec::Extrema);
        assert_eq!(
            "lattice:3x4".parse::<NodeSpec>().unwrap(),
            NodeSpec::Lattice { rows: 3, cols: 4 }
        );
        assert_eq!(
            "random:10".parse::<NodeSpec>().unwrap(),
            NodeSpec::Random { count: 10 }
        );
        for bad in [
            "",
            "lattice:3",
            "lattice:0x2",
            "random:-1",
            "random:0",
            "grid",
        ] {
            assert!(bad.parse::<NodeSpec>().is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn lattice_spans_the_field() {
        let l = lattice(5, 9, 3, 3).unwrap();
        assert_eq!(
            l,
            vec![
                (0, 0),
                (0, 4),
                (0, 8),
                (2, 0),
                (2, 4),
                (2, 8),
                (4, 0),
                (4, 4),
                (4, 8)
            ]
        );
        assert!(lattice(5, 9, 6, 3).is_err());
    }

    #[test]
    fn random_is_distinct_seeded_and_sorted() {
        for count in [1, 7, 30, 40] {
            let a = random(5, 8, count, 42).unwrap();
            assert_eq!(a, random(5, 8, count, 42).unwrap());
            assert_eq!(a.len(), count);
            assert!(a.windows(2).all(|w| w[0] < w[1]));
            validate(&a, 5, 8).unwrap();
        }
        assert_ne!(
            random(50, 50, 10, 1).unwrap(),
            random(50, 50, 10, 2).unwrap()
        );
        assert!(random(5, 8, 41, 0).is_err());
        assert_eq!(
            all(2, 3).unwrap(),
            vec![(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]
        );
    }
}
