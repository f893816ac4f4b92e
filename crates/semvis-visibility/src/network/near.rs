//! Near-end horizons: a second exact certificate of blocking, per node and direction bin, for the
//! lean walk ([`Algorithm::Lanes`](super::Algorithm::Lanes)).
//!
//! The walk of a blocked pair mostly stops within a few steps of one of its ends (on the Zeiss 1k
//! extrema 78 % within 15 steps of the nearer end), so most of the walk's time goes to pairs that a
//! look at each end's neighbourhood would settle. For a node `X`, an octant of directions and a bin
//! of the ratio `t = e / d` (minor over dominant steps, `[b / NB, (b + 1) / NB]`), the table keeps
//! a lower bound of the steepest rise `(h_j - z_X) / j` over the column-line crossings `j = 1..=K`
//! of every segment leaving `X` in that bin (`h_j` the terrain interpolated at step `j`). A segment
//! from `X` to `Y` with `d > K` dominant steps crosses those steps, and its height there is
//! `z_X + (z_Y - z_X) j / d`; so if `(z_Y - z_X) / d <= num / j` for the stored bound `num / j`,
//! some crossing is at or above the segment, and the pair is blocked (ties block, as in the walk).
//!
//! Everything is integer: the bound over a bin is the floor of the minimum of the piecewise
//! linear terrain over the range of minor offsets `[j b / NB, j (b + 1) / NB]` (its two end
//! values and the grid heights inside), minus `z_X`; the test is `(z_Y - z_X) j <= num d`. A
//! crossing whose range reaches outside the field is left out (any subset of the crossings gives
//! a valid bound). Like the first-crossing prefilter the certificate only ever claims "blocked"
//! where the walk would find a block, so the edge set is unchanged (`tests/lanes.rs`).

use super::lanes::Lean;
use super::End;
use crate::nodes::Node;

/// Node sets at least this large get the tables (below, building them costs more than they
/// save: measured on the Zeiss extrema, 23,801 nodes gain, and the tables cost ~60 us a node).
pub const MIN_NODES: usize = 8192;

/// Bins of `t = e / d` per octant.
pub(super) const BINS: usize = 32;
/// Column-line crossings from each end the table covers; pairs of at most this many dominant steps
/// are not tested (the crossing would not be interior).
pub(super) const STEPS: i64 = 32;

/// Per node, per octant ([`End::octant`](super::End) numbering) and bin, the bound `(num, j)`
/// packed as `num << 8 | j` (one 32-bit word: half the cache footprint of a pair).
pub(super) struct Horizons {
    bounds: Vec<i32>,
}

impl Horizons {
    /// The tables of `nodes` over `lean`'s field.
    pub(super) fn new(lean: &Lean, nodes: &[Node]) -> Horizons {
        use rayon::prelude::*;
        // A bin with no usable crossing: `num * d < z_Y - z_X` for every pair (`d >= 1`), and
        // `num * d` still fits `i32` wherever the lanes' arithmetic does.
        let none = (-(lean.max_z() as i32) - 1, 1);
        let mut bounds = vec![pack(none); nodes.len() * 8 * BINS];
        let (field, rows, cols) = lean.field_i32();
        let reach = STEPS as usize + 1;
        bounds
            .par_chunks_mut(8 * BINS)
            .zip(nodes.par_iter())
            .for_each(|(table, &(r, c))| {
                let (r, c) = (r as usize, c as usize);
                if r >= reach && c >= reach && r + reach < rows && c + reach < cols {
                    fill_interior(&field, cols, (r, c), table, none);
                } else {
                    fill(lean, (r as u32, c as u32), table, none);
                }
            });
        Horizons { bounds }
    }

    /// The packed words, `(node * 8 + octant) * BINS + bin`.
    pub(super) fn words(&self) -> &[i32] {
        &self.bounds
    }

    /// Where the bounds of the segment between nodes `x` (index `ix`) and `y` (index `iy`) are
    /// kept: in `x`'s table toward `y`, in `y`'s toward `x`; and the segment's dominant steps.
    /// `None` when the segment is too short for the tables.
    #[inline(always)]
    pub(super) fn slots(ix: usize, x: Node, iy: usize, y: Node) -> Option<(usize, usize, i64)> {
        let (dx, dy) = (y.1 as i64 - x.1 as i64, y.0 as i64 - x.0 as i64);
        let (d, e) = (dx.abs().max(dy.abs()), dx.abs().min(dy.abs()));
        if d <= STEPS {
            return None;
        }
        let bin = ((e as u32 * BINS as u32) / d as u32).min(BINS as u32 - 1) as usize;
        Some((
            (ix * 8 + End::octant(dx, dy)) * BINS + bin,
            (iy * 8 + End::octant(-dx, -dy)) * BINS + bin,
            d,
        ))
    }

    /// Whether the segment of `d` dominant steps from a node of height `zx` (bound at `slot`) to
    /// one of height `zy` is certainly blocked within [`STEPS`] steps of the first.
    #[inline(always)]
    pub(super) fn blocks(&self, slot: usize, d: i64, zx: i64, zy: i64) -> bool {
        let packed = self.bounds[slot];
        let (num, j) = ((packed >> 8) as i64, (packed & 0xff) as i64);
        (zy - zx) * j <= num * d
    }
}

/// Fills the `8 * BINS` bounds of the node at `(r, c)`.
fn fill(lean: &Lean, (r, c): Node, table: &mut [i32], none: (i32, i32)) {
    let (r, c) = (r as i64, c as i64);
    let z0 = lean.height(r, c).expect("node inside the field");
    let nb = BINS as i64;
    // Interpolated heights (times nb) at the bins' edges j b / nb, b = 0..=nb, and the lowest grid
    // height strictly inside each bin's range (`Some(None)`: one is outside the field).
    let mut edge = [None::<i64>; BINS + 1];
    let mut inner = [None::<Option<i64>>; BINS];
    for (o, bins) in table.chunks_mut(BINS).enumerate() {
        // Unit steps of the dominant and the minor axis in (row, col).
        let (dom, minor) = if o < 4 {
            let (sx, sy) = (sign(o & 2), sign(o & 1));
            ((0, sx), (sy, 0))
        } else {
            let (sy, sx) = (sign((o - 4) & 2), sign((o - 4) & 1));
            ((sy, 0), (0, sx))
        };
        let mut best = [none; BINS];
        for j in 1..=STEPS {
            let at = |m: i64| lean.height(r + dom.0 * j + minor.0 * m, c + dom.1 * j + minor.1 * m);
            // Grid heights m = 0..=j along this column line (None outside the field).
            let mut grid = [None::<i64>; STEPS as usize + 2];
            for (m, g) in grid.iter_mut().enumerate().take(j as usize + 2) {
                *g = at(m as i64);
            }
            for (b, slot) in edge.iter_mut().enumerate() {
                let x = j * b as i64;
                let (m0, f) = (x / nb, x % nb);
                *slot = match (grid[m0 as usize], f) {
                    (Some(z), 0) => Some(z * nb),
                    (Some(z), f) => grid[m0 as usize + 1].map(|z1| z * (nb - f) + z1 * f),
                    (None, _) => None,
                };
            }
            for (b, slot) in inner.iter_mut().enumerate() {
                // Grid offsets strictly inside (j b / nb, j (b + 1) / nb).
                let (lo, hi) = (j * b as i64, j * (b as i64 + 1));
                let mut m = lo / nb + 1;
                *slot = None;
                while m * nb < hi {
                    let g = grid[m as usize];
                    *slot = Some(match (*slot, g) {
                        (None, g) => g,
                        (Some(Some(a)), Some(g)) => Some(a.min(g)),
                        _ => None,
                    });
                    m += 1;
                }
            }
            for b in 0..BINS {
                let low = match (edge[b], edge[b + 1], inner[b]) {
                    (Some(a), Some(z), None) => a.min(z),
                    (Some(a), Some(z), Some(Some(g))) => a.min(z).min(g * nb),
                    _ => continue,
                };
                let num = (low.div_euclid(nb) - z0) as i32;
                // num / j > best / its j ?
                if num as i64 * best[b].1 as i64 > best[b].0 as i64 * j {
                    best[b] = (num, j as i32);
                }
            }
        }
        for (slot, &b) in bins.iter_mut().zip(&best) {
            *slot = pack(b);
        }
    }
}

/// [`fill`] for a node at least `STEPS + 1` pixels from every edge of the field (`z`, `cols`
/// columns): every height it reads is inside, so no checks; the same bounds.
fn fill_interior(
    z: &[i32],
    cols: usize,
    (r, c): (usize, usize),
    table: &mut [i32],
    none: (i32, i32),
) {
    let nb = BINS as i32;
    let at0 = (r * cols + c) as isize;
    let z0 = z[at0 as usize];
    let mut grid = [0i32; STEPS as usize + 2];
    let mut edge = [0i32; BINS + 1];
    for (o, bins) in table.chunks_mut(BINS).enumerate() {
        // Flat steps of the dominant and the minor axis.
        let cols = cols as isize;
        let (dom, minor) = if o < 4 {
            (sign(o & 2) as isize, sign(o & 1) as isize * cols)
        } else {
            (
                sign((o - 4) & 2) as isize * cols,
                sign((o - 4) & 1) as isize,
            )
        };
        let mut best = [none; BINS];
        for j in 1..=STEPS as i32 {
            let line = at0 + dom * j as isize;
            for (m, g) in grid.iter_mut().enumerate().take(j as usize + 1) {
                *g = z[(line + minor * m as isize) as usize];
            }
            for (b, slot) in edge.iter_mut().enumerate() {
                let x = j * b as i32;
                let (m0, f) = ((x / nb) as usize, x % nb);
                *slot = if f == 0 {
                    grid[m0] * nb
                } else {
                    grid[m0] * (nb - f) + grid[m0 + 1] * f
                };
            }
            for b in 0..BINS {
                let (lo, hi) = (j * b as i32, j * (b as i32 + 1));
                let mut low = edge[b].min(edge[b + 1]);
                let mut m = lo / nb + 1;
                while m * nb < hi {
                    low = low.min(grid[m as usize] * nb);
                    m += 1;
                }
                let num = low.div_euclid(nb) - z0;
                if num as i64 * best[b].1 as i64 > best[b].0 as i64 * j as i64 {
                    best[b] = (num, j);
                }
            }
        }
        for (slot, &b) in bins.iter_mut().zip(&best) {
            *slot = pack(b);
        }
    }
}

/// `num << 8 | j` (`|num| < 2^23`, `1 <= j < 256`; `num` is at most the highest height, plus
/// one for a bin with no crossing).
fn pack((num, j): (i32, i32)) -> i32 {
    (num << 8) | j
}

fn sign(bit: usize) -> i64 {
    if bit == 0 {
        1
    } else {
        -1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exact::Plain;
    use crate::network::Terrain;
    use crate::series::Criterion;
    use ndarray::Array2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every pair a table calls blocked is blocked by the exact walk (both criteria), and the
    /// tables settle many pairs (so the check is not vacuous). Fields: i.i.d. 8- and 16-bit,
    /// terraces (ties), and a smooth ramp with bumps (long sight lines, blocks far from the ends).
    #[test]
    fn every_claim_of_blocking_is_true() {
        let (rows, cols) = (44, 52);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let fields: Vec<Array2<f32>> = vec![
            Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..256) as f32),
            Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..65536) as f32),
            Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..4) as f32),
            Array2::from_shape_fn((rows, cols), |(r, c)| {
                ((r + c) / 3 + (r * c) % 7 + if (r / 5 + c / 5) % 4 == 0 { 9 } else { 0 }) as f32
            }),
        ];
        for z in &fields {
            let t = Terrain::new(z).unwrap();
            let lean = Lean::new(&t).unwrap();
            let nodes = crate::nodes::all(rows, cols).unwrap();
            let near = Horizons::new(&lean, &nodes);
            let height = |n: Node| z[[n.0 as usize, n.1 as usize]] as i64;
            let mut claims = [0usize; 2];
            for (i, &x) in nodes.iter().enumerate() {
                for (k, &y) in nodes.iter().enumerate() {
                    let Some((sx, _, d)) = Horizons::slots(i, x, k, y) else {
                        continue;
                    };
                    let (zx, zy) = (height(x), height(y));
                    // Natural: from either end; horizontal: from the lower end, level line.
                    if near.blocks(sx, d, zx, zy) {
                        claims[0] += 1;
                        assert!(!t.los::<Plain>(x, y, Criterion::Natural), "{x:?} {y:?}");
                    }
                    if zx <= zy && near.blocks(sx, d, zx, zx) {
                        claims[1] += 1;
                        assert!(!t.los::<Plain>(x, y, Criterion::Horizontal), "{x:?} {y:?}");
                    }
                }
            }
            assert!(claims.iter().all(|&c| c > 1000), "{claims:?}");
        }
    }

    /// The bound of one bin worked by hand: a node at height 10 on a flat field of 10 with one
    /// pixel of 30 two columns to its right (octant 0, t in [0, 1/32]): the steepest rise is
    /// (30 - 10) / 2 at j = 2, since the crossing at step 2 lies at minor offsets [0, 1/16] whose
    /// lowest terrain is the 30 pixel's interpolation with its lower neighbour: floor(30 - 20/16).
    #[test]
    fn a_bound_by_hand() {
        let mut z = Array2::from_elem((40, 80), 10f32);
        z[[5, 7]] = 30.0;
        let t = Terrain::new(&z).unwrap();
        let lean = Lean::new(&t).unwrap();
        let near = Horizons::new(&lean, &[(5, 5)]);
        // Bin 0 of octant 0 (dx > 0, dy >= 0): minor offsets 2 * [0, 1/32] at j = 2, between
        // rows 5 (30) and 6 (10): lowest 30 - 20 * 2/32 = 28.75 -> 28, rise 18 over 2 steps.
        let word = near.words()[0];
        assert_eq!((word >> 8, word & 0xff), (18, 2));
        // A target 40 columns right at height 10 + 18 * 40 / 2 = 370 is blocked (tie), one at
        // 371 is not certified.
        assert!(near.blocks(0, 40, 10, 370));
        assert!(!near.blocks(0, 40, 10, 371));
    }
}
