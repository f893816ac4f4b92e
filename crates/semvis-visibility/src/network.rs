//! The exact 3D visibility network of a height field.
//!
//! # Definition
//! The terrain is a height field `Z` (row = y, column = x), always the full field. Nodes are a chosen
//! list of grid points ([`crate::nodes`]); node id = position in that list. Nodes `a` and `b` are
//! joined iff the straight segment from `(x_a, y_a, Z_a)` to `(x_b, y_b, Z_b)` passes strictly above
//! the terrain at every point where its xy-projection crosses a grid line strictly between `a` and
//! `b`:
//! - at a crossing of the column line `x = c` (`c` an integer strictly between `x_a` and `x_b`) at
//!   fractional `y`, the terrain height is the linear interpolation of `Z` at `(floor(y), c)` and
//!   `(ceil(y), c)`; likewise for row-line crossings;
//! - a crossing exactly at a grid node uses that node's height, counted once;
//! - the segment's height there is `Z_a + (Z_b - Z_a) t`, `t` the fraction of the way from `a` to `b`;
//! - a crossing at exactly the segment's height blocks;
//! - nodes with no crossing between them (8-neighbours) are always joined.
//!
//! The horizontal variant requires every crossing's terrain height to be strictly below
//! `min(Z_a, Z_b)` (the natural test with both ends lowered to that minimum).
//!
//! On a single row this is exactly the 1D natural (horizontal) visibility graph of the row.
//!
//! # Exactness
//! With `D = |x_b - x_a|`, a column crossing `i` steps from `a` lies at `t = i / D` and its `y` has
//! fractional part `f / D` for an integer `f`; multiplying the comparison by `D` gives
//! `Z_0 (D - f) + Z_1 f >= Z_a (D - i) + Z_b i` (blocks), with integer weights. Row crossings likewise
//! with `E = |y_b - y_a|`. These are decided exactly by the strategies of the crate's exact module:
//! plain f64 when the field's values and spans leave no room for rounding (every 8/16-bit micrograph),
//! filtered exact expansion arithmetic otherwise. Heights must be finite.
//!
//! # Algorithm
//! Every unordered pair is tested once, in parallel (rayon; node `u` is paired with node `n - 1 - u`
//! in one task so the tasks are of equal size). A test walks from the lower end (where the segment
//! is lowest and rough terrain blocks soonest) along the dominant axis (a transposed copy of the
//! field serves steep segments), one column step at a time with an incremental, division-free
//! state, and stops at the first blocking crossing. Before the walk, the strip next to each end and
//! the middle (and quarters) of long segments are probed, since rough terrain blocks near the ends
//! and smooth terrain with broad hills blocks in the middle. A min/max pyramid accelerates long
//! walks: level `k` stores the maximum and minimum of `Z` over `(2^k + 1) x (2^k + 1)` blocks
//! overlapping by one row and column, so every interpolated height of a run of `2^k` column steps
//! lies between the extremes of the (at most two) blocks holding the run. The run is skipped when
//! the segment's lowest point over it is strictly above their maximum, and the pair is blocked when
//! its highest point is at or below their minimum; both comparisons are exact as above, so the
//! pyramid never changes an answer.
//!
//! The sweep ([`Algorithm::Sweep`]) decides the same pairs per source instead of per pair: each
//! node, as the lower end of its pairs, sweeps the columns outward in each of the eight octants
//! and keeps, per narrow bin of directions, certified lower and upper bounds of the terrain's
//! slope as seen from it; a target is blocked, visible, or decided by exact tests of the strips
//! next to the one column whose bound reaches it, and only the pairs the bounds leave open are
//! walked. The argument and the bounds are in the source of the `sweep` module. A source whose
//! sweep costs more than its walks would (a high node over lower terrain, with few targets) stops
//! sweeping and walks the rest. On fields that are not 8/16-bit, [`Algorithm::Auto`] sweeps when
//! the nodes cover at least [`SWEEP_MIN_DENSITY`] of the pixels; both algorithms give identical
//! networks (property tests in `tests/sweep.rs`), and the walk stays the oracle.
//!
//! The lanes ([`Algorithm::Lanes`], what `Auto` runs on 8/16-bit fields) decide the same pairs
//! with the same strip tests in a lean form: 8/16-bit copies of the two views, integer
//! arithmetic, walks alternating from both ends, eight pairs per AVX2 vector; before any walk, a
//! vectorised prefilter (the first crossings from both ends) and, for node sets of
//! [`NEAR_MIN_NODES`] or more, the near-end horizons (module `near`: per node, octant and bin of
//! directions, an exact integer bound of the steepest rise over the first 32 column crossings,
//! which settles most blocked pairs without reading the terrain). Sources are taken in blocks close
//! together on the field against tiles of targets, so a target's horizon word is loaded once per
//! block. Identical networks by `tests/lanes.rs` and the claim-by-claim check in `near`.

use crate::exact::{plain_is_exact, Cmp, Plain, Robust};
use crate::graph::{Counts, Csr};
use crate::nodes::{validate, Node};
use crate::series::Criterion;
use crate::VisibilityError;
use ndarray::{Array2, ArrayView2};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

mod lanes;
mod near;
mod sweep;

pub use lanes::Simd;
/// Node sets at least this large get the lanes' near-end horizons (a second exact certificate of
/// blocking, per node and direction; see `PROFILE.md`).
pub use near::MIN_NODES as NEAR_MIN_NODES;

/// How the network's pairs are decided. Every algorithm gives the same, exact, network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Algorithm {
    /// One exact line walk per unordered pair (with the prefilter and the pyramid): the oracle,
    /// and the fastest for sparse node sets.
    Pairwise,
    /// One sweep per source over certified per-direction bounds, walking only the pairs the
    /// bounds leave undecided (see the [module docs](self#algorithm)).
    Sweep,
    /// The pairwise walk's pairs and tests in a lean form: integer heights, a vectorised
    /// prefilter and near-end horizons, walks alternating from both ends, eight pairs per AVX2
    /// vector where the CPU has it ([`Simd`]); fields whose heights do not lift exactly to
    /// integers in `0..=65535` (by an offset and a power-of-two factor) are walked pairwise
    /// (module `lanes`).
    Lanes,
    /// [`Algorithm::Lanes`] on fields whose heights are, or lift exactly to, integers in
    /// `0..=65535` (8- and 16-bit micrographs and their block means), whatever the node set; on other fields [`Algorithm::Sweep`] when the nodes
    /// cover at least [`SWEEP_MIN_DENSITY`] of the pixels, else [`Algorithm::Pairwise`].
    /// Measured (2 cores, same run, 2026-12-20): the strict extrema of the Zeiss 1k micrograph
    /// 91 s by the lanes against 241 s pairwise (2.7x); every cell of a 256^2 i.i.d. field 11.6 s
    /// against 31.8 s by the sweep; see `benches/peers/PROFILE.md`.
    #[default]
    Auto,
}

/// Fraction of the field's pixels that the nodes must cover for [`Algorithm::Auto`] to sweep: a
/// source's sweep reads part of the field whatever the node count, so sparse node sets walk.
/// Measured (2 cores, 2026-12-16): every cell of 128^2 / 256^2 i.i.d. fields 1.4x / 2.3x faster
/// by the sweep than the pairwise walk; the strict extrema (13 % of the pixels) of the Zeiss
/// micrographs about even (512: 9.2 s vs 10.8 s; 1k: 173 s vs 193 s) and of the smoother
/// 1280x960 multipage Zeiss page slower (119 s vs 56 s), 6000 random nodes over 1280x960 2.7x
/// slower: so sparse sets walk. (Integer fields run the lanes, faster than both.)
pub const SWEEP_MIN_DENSITY: f64 = 0.25;

impl Algorithm {
    /// `"pairwise"`, `"sweep"`, `"lanes"` or `"auto"`, as in the CLI.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Pairwise => "pairwise",
            Algorithm::Sweep => "sweep",
            Algorithm::Lanes => "lanes",
            Algorithm::Auto => "auto",
        }
    }

    /// The algorithm `Auto` stands for with `nodes` nodes over a `rows` x `cols` field whose
    /// heights are not 8/16-bit integers (on those, `Auto` runs [`Algorithm::Lanes`]): the sweep
    /// for dense node sets, else `Lanes`, which walks such fields pairwise and says so in
    /// [`PairStats::algorithm`].
    pub fn resolve(self, nodes: usize, rows: usize, cols: usize) -> Algorithm {
        match self {
            Algorithm::Auto => {
                let cells = (rows * cols).max(1) as f64;
                if nodes as f64 >= SWEEP_MIN_DENSITY * cells {
                    Algorithm::Sweep
                } else {
                    Algorithm::Lanes
                }
            }
            other => other,
        }
    }
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Algorithm {
    type Err = String;

    /// Parses `pairwise`, `sweep`, `lanes` or `auto`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "pairwise" => Ok(Algorithm::Pairwise),
            "sweep" => Ok(Algorithm::Sweep),
            "lanes" => Ok(Algorithm::Lanes),
            "auto" => Ok(Algorithm::Auto),
            other => Err(format!(
                "unknown algorithm {other:?} (expected pairwise, sweep, lanes or auto)"
            )),
        }
    }
}

/// How a network's pairs were decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PairStats {
    /// The algorithm that ran (never `Auto`).
    pub algorithm: Algorithm,
    /// Unordered node pairs, `n (n - 1) / 2`.
    pub pairs: u64,
    /// Pairs decided without a line walk: by the pairwise prefilter, or by the sweep's bounds
    /// (including the pairs of closed bins, which are never enumerated).
    pub pairs_certified: u64,
    /// Pairs decided by the exact line walk.
    pub pairs_walked: u64,
    /// The vector level of [`Algorithm::Lanes`]; `None` for the other algorithms (and for a
    /// field the lanes leave to the pairwise walk).
    pub simd: Option<Simd>,
}

/// Levels of the max-pyramid: blocks up to `2^MAX_LEVEL` pixels wide.
const MAX_LEVEL: u32 = 7;

/// The smallest pyramid level tried: below it a direct test is as cheap as a block test.
const MIN_LEVEL: u32 = 3;

/// Direct steps before the pyramid is tried: most pairs over rough terrain are blocked by then.
const WARMUP: i64 = 6;

/// Probes before the walk are at least this many column steps apart.
const PROBE_GAP: i64 = 8;

/// One orientation of the field with its max-pyramid.
#[derive(Debug, Clone)]
struct View {
    cols: usize,
    z: Vec<f32>,
    /// `levels[k - 1]` is level `k`.
    levels: Vec<Level>,
}

#[derive(Debug, Clone)]
struct Level {
    brows: usize,
    bcols: usize,
    /// `[max, min]` of each block.
    mm: Vec<[f32; 2]>,
}

/// What a pyramid block says about a run of crossings.
enum Run {
    /// Every crossing in the run is strictly below the segment.
    Clear,
    /// Every crossing in the run is at or above the segment, and there is one.
    Blocked,
    /// Neither: look closer.
    Unknown,
}

impl View {
    fn new(rows: usize, cols: usize, z: Vec<f32>) -> View {
        let mut levels: Vec<Level> = Vec::new();
        for k in 1..=MAX_LEVEL {
            let l = 1usize << k;
            if l > rows.max(cols) * 2 {
                break;
            }
            let brows = rows.saturating_sub(1).div_ceil(l).max(1);
            let bcols = cols.saturating_sub(1).div_ceil(l).max(1);
            let mut mm = vec![[f32::NEG_INFINITY, f32::INFINITY]; brows * bcols];
            for br in 0..brows {
                for bc in 0..bcols {
                    let m = &mut mm[br * bcols + bc];
                    if k == 1 {
                        for r in 2 * br..=(2 * br + 2).min(rows - 1) {
                            for c in 2 * bc..=(2 * bc + 2).min(cols - 1) {
                                let v = z[r * cols + c];
                                m[0] = m[0].max(v);
                                m[1] = m[1].min(v);
                            }
                        }
                    } else {
                        // Union of the four half-size blocks (which overlap the same way).
                        let prev = &levels[k as usize - 2];
                        for r in 2 * br..(2 * br + 2).min(prev.brows) {
                            for c in 2 * bc..(2 * bc + 2).min(prev.bcols) {
                                let p = prev.mm[r * prev.bcols + c];
                                m[0] = m[0].max(p[0]);
                                m[1] = m[1].min(p[1]);
                            }
                        }
                    }
                }
            }
            levels.push(Level { brows, bcols, mm });
        }
        View { cols, z, levels }
    }

    /// The walk state at column step `i`. The quotient comes from a float estimate corrected to
    /// the exact integer (integer division is the slowest instruction on this path).
    #[inline(always)]
    fn walk_at(&self, s: &Seg, i: i64) -> Walk {
        let num = i * s.e;
        let mut q = (num as f64 / s.d as f64) as i64;
        let mut f = num - q * s.d;
        while f < 0 {
            q -= 1;
            f += s.d;
        }
        while f >= s.d {
            q += 1;
            f -= s.d;
        }
        Walk {
            i,
            q,
            f,
            p: (s.ra + s.sy * q) * self.cols as i64 + s.ca + s.sx * i,
        }
    }

    /// Tests strip `w.i` (between column steps `i` and `i + 1`): the row line crossed strictly inside
    /// it, if any, and the column line at step `i + 1` if it lies before `b`. Returns whether one of
    /// them blocks; otherwise advances `w` to step `i + 1`.
    #[inline(always)]
    fn strip_blocks<C: Cmp>(&self, s: &Seg, w: &mut Walk) -> bool {
        let (d, e) = (s.d, s.e);
        let z = &self.z[..];
        let at = |p: i64| z[p as usize] as f64;
        let mut f1 = w.f + e;
        let mut q1 = w.q;
        let mut pc = w.p + s.sx; // (row of q1, x(i + 1))
        if f1 >= d {
            f1 -= d;
            q1 += 1;
            pc += s.row_step;
            if f1 != 0 {
                // Row line ra + sy q1 crossed at x-offset i + (d - f) / e, t = q1 / e; the
                // interpolation weights times e are f1 (at x(i)) and d - f (at x(i + 1)).
                let pr = w.p + s.row_step;
                if C::ge(
                    at(pr),
                    f1 as f64,
                    at(pr + s.sx),
                    (d - w.f) as f64,
                    s.za,
                    (e - q1) as f64,
                    s.zb,
                    q1 as f64,
                ) {
                    return true;
                }
            }
        }
        let i1 = w.i + 1;
        if i1 < d {
            // Column line x(i + 1) crossed at y-offset q1 + f1 / d, t = i1 / d.
            let (h1, w1) = if f1 == 0 {
                (0.0, 0.0)
            } else {
                (at(pc + s.row_step), f1 as f64)
            };
            if C::ge(
                at(pc),
                (d - f1) as f64,
                h1,
                w1,
                s.za,
                (d - i1) as f64,
                s.zb,
                i1 as f64,
            ) {
                return true;
            }
        }
        *w = Walk {
            i: i1,
            q: q1,
            f: f1,
            p: pc,
        };
        false
    }

    /// What the pyramid says about the run of column steps `w.i..i_end` (level `k`, `x(i)` aligned
    /// to `2^k`, `w.i + 1 < d`): clear when the segment's lowest point over the run is strictly above
    /// the blocks' maximum, blocked when its highest point is at or below their minimum (the run
    /// holds the column crossing at step `w.i + 1`, so it is not empty).
    #[inline(always)]
    fn run_test<C: Cmp>(&self, s: &Seg, w: &Walk, i_end: i64, k: u32) -> Run {
        let lvl = &self.levels[k as usize - 1];
        let x = s.ca + s.sx * w.i;
        let bc = if s.sx > 0 { x >> k } else { (x >> k) - 1 } as usize;
        // An upper bound of ceil(i_end e / d) (a larger row range only makes the test stricter).
        let q_hi = (((i_end * s.e) as f64 / s.d as f64) as i64 + 1).min(s.e);
        let (r_lo, r_hi) = if s.sy > 0 {
            (s.ra + w.q, s.ra + q_hi)
        } else {
            (s.ra - q_hi, s.ra - w.q)
        };
        let last = lvl.brows - 1;
        let b_lo = ((r_lo >> k) as usize).min(last);
        let b_hi = if r_hi > r_lo {
            (((r_hi - 1) >> k) as usize).clamp(b_lo, last)
        } else {
            b_lo
        };
        let mut m = lvl.mm[b_lo * lvl.bcols + bc];
        if b_hi > b_lo {
            let o = lvl.mm[b_hi * lvl.bcols + bc];
            m = [m[0].max(o[0]), m[1].min(o[1])];
        }
        // za <= zb (the walk starts at the lower end): the segment rises along the run.
        let (lo, hi) = (w.i, i_end);
        let d = s.d as f64;
        let seg = |i: i64| (s.za, (s.d - i) as f64, s.zb, i as f64);
        let (a, wa, b, wb) = seg(lo);
        if !C::ge(m[0] as f64, d, 0.0, 0.0, a, wa, b, wb) {
            return Run::Clear;
        }
        let (a, wa, b, wb) = seg(hi);
        if C::ge(m[1] as f64, d, 0.0, 0.0, a, wa, b, wb) {
            return Run::Blocked;
        }
        Run::Unknown
    }

    /// Line of sight along the dominant axis (`d >= e`, `d >= 2`).
    #[inline]
    fn sees<C: Cmp>(&self, s: &Seg) -> bool {
        let d = s.d;
        // Rough terrain mostly blocks right next to the ends: test the strip at the lower end `a`,
        // then the one at `b`, then the rest from `a`.
        let mut w = Walk {
            i: 0,
            q: 0,
            f: 0,
            p: s.ra * self.cols as i64 + s.ca,
        };
        if self.strip_blocks::<C>(s, &mut w) {
            return false;
        }
        // Step d - 1: (d - 1) e = (e - 1) d + (d - e) for e > 0.
        let (q, f) = if s.e > 0 { (s.e - 1, d - s.e) } else { (0, 0) };
        let mut wb = Walk {
            i: d - 1,
            q,
            f,
            p: (s.ra + s.sy * q) * self.cols as i64 + s.ca + s.sx * (d - 1),
        };
        if self.strip_blocks::<C>(s, &mut wb) {
            return false;
        }
        // Smooth terrain blocks long segments with broad hills: probe the middle, then the quarters,
        // eighths, ... (coarse to fine, so a wide blocking stretch is found after a few probes)
        // while the probes are at least PROBE_GAP column steps apart.
        let mut parts = 2;
        while d >= PROBE_GAP * parts {
            for j in (1..parts).step_by(2) {
                let mut p = self.walk_at(s, d * j / parts);
                if self.strip_blocks::<C>(s, &mut p) {
                    return false;
                }
            }
            parts *= 2;
        }
        let top = self.levels.len() as u32;
        // Pyramid budget: the largest level worth trying. A failed try lowers it, a skip or every
        // aligned position of the next level raises it, so rough terrain costs few failed tries.
        let mut level = top;
        while w.i < d - 1 {
            let x = s.ca + s.sx * w.i;
            if level < top && x & ((2 << level) - 1) == 0 {
                level += 1;
            }
            let k = level.min(x.trailing_zeros());
            if k >= MIN_LEVEL && w.i >= WARMUP {
                let i_end = (w.i + (1 << k)).min(d);
                match self.run_test::<C>(s, &w, i_end, k) {
                    Run::Clear => {
                        if i_end >= d - 1 {
                            return true; // the last strip was tested first
                        }
                        w = self.walk_at(s, i_end);
                        level = (k + 1).min(top);
                        continue;
                    }
                    Run::Blocked => return false,
                    Run::Unknown => level = k - 1,
                }
            }
            if self.strip_blocks::<C>(s, &mut w) {
                return false;
            }
        }
        true
    }
}

/// Position of a walk along a segment: column step `i`, the row offset `q + f / d` of the segment
/// there, and the flat index `p` of the grid node at row `ra + sy q`, column `x(i)`.
struct Walk {
    i: i64,
    q: i64,
    f: i64,
    p: i64,
}

/// A segment in view coordinates: from `(ra, ca)` to `ra + sy e`, `ca + sx d`, with end heights.
struct Seg {
    ra: i64,
    ca: i64,
    d: i64,
    e: i64,
    sx: i64,
    sy: i64,
    /// `sy` times the row length of the view.
    row_step: i64,
    za: f64,
    zb: f64,
}

/// A node prepared for the all-pairs loop: position, height, and per direction octant the minimum of
/// the two grid heights between which a segment leaving it first crosses a grid line.
struct End {
    r: i64,
    c: i64,
    z: f64,
    /// Indexed by [`End::octant`].
    first: [f32; 8],
}

impl End {
    /// The octant of direction `(dx, dy)` (column, row steps; `d >= 2`), as the walk sees it:
    /// 0-3 when `|dx| >= |dy|` (`2 * (dx < 0) + (dy < 0)`), 4-7 otherwise (`4 + 2 * (dy < 0) +
    /// (dx < 0)`). A zero component counts as positive, as in the walk.
    #[inline(always)]
    fn octant(dx: i64, dy: i64) -> usize {
        let (nx, ny) = ((dx < 0) as usize, (dy < 0) as usize);
        if dx.abs() >= dy.abs() {
            2 * nx + ny
        } else {
            4 + 2 * ny + nx
        }
    }

    /// A sufficient test for blocking that reads no terrain: the segment's first crossing from
    /// either end lies between two grid points whose lower height is stored, and the segment is
    /// blocked there if that height is already at or above it (`t = 1 / d` from that end). Exact
    /// (the same comparisons as the walk), so it never changes an answer; it saves the walk its
    /// set-up and a cache miss at the far end for most pairs over rough terrain.
    #[inline(always)]
    fn first_crossings_block<C: Cmp>(a: &End, b: &End, horizontal: bool) -> bool {
        let (dx, dy) = (b.c - a.c, b.r - a.r);
        let d = dx.abs().max(dy.abs());
        if d < 2 {
            return false;
        }
        let (za, zb) = if horizontal {
            let m = a.z.min(b.z);
            (m, m)
        } else {
            (a.z, b.z)
        };
        let (df, d1) = (d as f64, (d - 1) as f64);
        C::ge(
            a.first[End::octant(dx, dy)] as f64,
            df,
            0.0,
            0.0,
            za,
            d1,
            zb,
            1.0,
        ) || C::ge(
            b.first[End::octant(-dx, -dy)] as f64,
            df,
            0.0,
            0.0,
            zb,
            d1,
            za,
            1.0,
        )
    }
}

/// The position of `(r, c)` on the Z-order (Morton) curve: bits of row and column interleaved.
fn z_order((r, c): Node) -> u64 {
    let spread = |v: u32| {
        let mut x = v as u64;
        x = (x | x << 16) & 0x0000_ffff_0000_ffff;
        x = (x | x << 8) & 0x00ff_00ff_00ff_00ff;
        x = (x | x << 4) & 0x0f0f_0f0f_0f0f_0f0f;
        x = (x | x << 2) & 0x3333_3333_3333_3333;
        x = (x | x << 1) & 0x5555_5555_5555_5555;
        x
    };
    spread(r) << 1 | spread(c)
}

/// A height field prepared for line-of-sight tests: the field, its transpose, their max-pyramids and
/// the arithmetic strategy proven exact for its values. Build once, test many pairs.
#[derive(Debug, Clone)]
pub struct Terrain {
    rows: usize,
    cols: usize,
    views: [View; 2],
    plain: bool,
}

impl Terrain {
    /// Prepares `z` (finite heights, at most 2^24 pixels per side; an array or a view of one, not
    /// copied before this preparation).
    pub fn new<'a>(z: impl Into<ArrayView2<'a, f32>>) -> Result<Terrain, VisibilityError> {
        let z: ArrayView2<'a, f32> = z.into();
        let (rows, cols) = z.dim();
        if rows > 1 << 24 || cols > 1 << 24 || rows.saturating_mul(cols) > 1 << 31 {
            return Err(VisibilityError::TooLarge { rows, cols });
        }
        if let Some(index) = z.iter().position(|v| !v.is_finite()) {
            return Err(VisibilityError::NonFinite {
                what: "height field",
                index,
            });
        }
        let flat: Vec<f32> = z.iter().copied().collect();
        let mut t = vec![0f32; flat.len()];
        for r in 0..rows {
            for c in 0..cols {
                t[c * rows + r] = flat[r * cols + c];
            }
        }
        let plain = plain_is_exact(flat.iter().map(|&v| v as f64), rows.max(cols) as u64);
        Ok(Terrain {
            rows,
            cols,
            views: [View::new(rows, cols, flat), View::new(cols, rows, t)],
            plain,
        })
    }

    /// Rows of the field.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns of the field.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Whether plain f64 arithmetic was proven exact for this field (else the filtered exact
    /// arithmetic is used; both give the same, exact, answers).
    pub fn uses_plain_arithmetic(&self) -> bool {
        self.plain
    }

    /// Height at grid point `(row, col)`.
    pub fn height(&self, (r, c): Node) -> f32 {
        self.views[0].z[r as usize * self.cols + c as usize]
    }

    /// Whether grid points `a` and `b` (inside the field, distinct) are joined, by `criterion`.
    pub fn line_of_sight(&self, a: Node, b: Node, criterion: Criterion) -> bool {
        if self.plain {
            self.los::<Plain>(a, b, criterion)
        } else {
            self.los::<Robust>(a, b, criterion)
        }
    }

    #[inline]
    fn los<C: Cmp>(&self, a: Node, b: Node, criterion: Criterion) -> bool {
        let (mut za, mut zb) = (self.height(a) as f64, self.height(b) as f64);
        // Walk from the lower end, where the segment is lowest and blocking most likely (the
        // definition is symmetric in a and b, and every comparison exact, so the answer is the same).
        let (a, b) = if za <= zb { (a, b) } else { (b, a) };
        if za > zb {
            std::mem::swap(&mut za, &mut zb);
        }
        let (ra, ca, rb, cb) = (a.0 as i64, a.1 as i64, b.0 as i64, b.1 as i64);
        let (dx, dy) = (cb - ca, rb - ra);
        if criterion == Criterion::Horizontal {
            za = za.min(zb);
            zb = za;
        }
        let sgn = |v: i64| if v < 0 { -1 } else { 1 };
        let (view, seg) = if dx.abs() >= dy.abs() {
            (
                &self.views[0],
                Seg {
                    ra,
                    ca,
                    d: dx.abs(),
                    e: dy.abs(),
                    sx: sgn(dx),
                    sy: sgn(dy),
                    row_step: sgn(dy) * self.cols as i64,
                    za,
                    zb,
                },
            )
        } else {
            (
                &self.views[1],
                Seg {
                    ra: ca,
                    ca: ra,
                    d: dy.abs(),
                    e: dx.abs(),
                    sx: sgn(dy),
                    sy: sgn(dx),
                    row_step: sgn(dx) * self.rows as i64,
                    za,
                    zb,
                },
            )
        };
        seg.d <= 1 || view.sees::<C>(&seg)
    }

    /// Tests every unordered pair of `nodes` in parallel; calls `found(u, list)` once for each node
    /// `u` with its neighbours `v > u`, ascending. Returns the number of pairs walked.
    fn all_pairs<C: Cmp>(
        &self,
        nodes: &[Node],
        criterion: Criterion,
        found: &(impl Fn(usize, &[u32]) + Sync),
    ) -> u64 {
        let n = nodes.len();
        let ends: Vec<End> = nodes.iter().map(|&p| self.end(p)).collect();
        let horizontal = criterion == Criterion::Horizontal;
        let walked = AtomicU64::new(0);
        // Node u tests n - 1 - u partners: pairing u = p with u = n - 1 - p gives every task about
        // n tests, which balances the threads.
        (0..n.div_ceil(2))
            .into_par_iter()
            .for_each_init(Vec::new, |buf: &mut Vec<u32>, p| {
                let w = n - 1 - p;
                let mut walks = 0u64;
                for u in if w == p { p..p + 1 } else { p..p + 2 } {
                    let u = if u == p { p } else { w };
                    buf.clear();
                    let a = &ends[u];
                    for (v, b) in ends.iter().enumerate().skip(u + 1) {
                        if End::first_crossings_block::<C>(a, b, horizontal) {
                            continue;
                        }
                        walks += 1;
                        if self.los::<C>(nodes[u], nodes[v], criterion) {
                            buf.push(v as u32);
                        }
                    }
                    found(u, buf);
                }
                walked.fetch_add(walks, Ordering::Relaxed);
            });
        walked.into_inner()
    }

    /// [`Terrain::all_pairs`] by the lean walk at `simd` over `lean`.
    fn all_pairs_lanes(
        &self,
        lean: &lanes::Lean,
        nodes: &[Node],
        criterion: Criterion,
        simd: Simd,
        found: &(impl Fn(usize, &[u32]) + Sync),
    ) -> u64 {
        let n = nodes.len();
        // The ends in the lean copy's heights (lifted: offset and power-of-two scale).
        let ends: Vec<End> = nodes
            .iter()
            .map(|&p| {
                let e = self.end(p);
                End {
                    z: lean.lift(e.z),
                    first: e.first.map(|f| lean.lift(f as f64) as f32),
                    ..e
                }
            })
            .collect();
        // The near-end tables cost ~60 us a node to build: worth it once each node has thousands
        // of pairs to settle.
        let near = (n >= near::MIN_NODES).then(|| near::Horizons::new(lean, nodes));
        let table = lanes::NodeTable::new(&ends, lean);
        // Blocks of sources close together on the field (Z order) meet tiles of targets: the
        // directions from a target to the sources of a block are nearly one, so its near-end
        // word for all of them is mostly one cache line, loaded once per block and tile.
        const BLOCK: usize = 256;
        const TILE: usize = 256;
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by_key(|&u| z_order(nodes[u as usize]));
        let walked = AtomicU64::new(0);
        order.par_chunks(BLOCK).for_each_init(
            || {
                let cands: Vec<Vec<u32>> = (0..BLOCK).map(|_| Vec::new()).collect();
                (cands, lanes::Scratch::default(), Vec::new())
            },
            |(cands, scratch, buf), sources| {
                let mut walks = 0u64;
                cands.iter_mut().for_each(Vec::clear);
                let first = sources.iter().min().map_or(n, |&u| u as usize + 1);
                for t0 in (first..n).step_by(TILE) {
                    let t1 = (t0 + TILE).min(n);
                    for (&u, cand) in sources.iter().zip(cands.iter_mut()) {
                        let u = u as usize;
                        let targets = t0.max(u + 1)..t1.max(u + 1);
                        lanes::candidates_at(
                            simd,
                            &table,
                            near.as_ref(),
                            nodes,
                            &ends,
                            u,
                            targets,
                            criterion,
                            cand,
                        );
                    }
                }
                for (&u, cand) in sources.iter().zip(cands.iter()) {
                    walks += cand.len() as u64;
                    let u = u as usize;
                    lanes::decide(lean, nodes, u, cand, criterion, simd, scratch, buf);
                    found(u, buf);
                }
                walked.fetch_add(walks, Ordering::Relaxed);
            },
        );
        walked.into_inner()
    }

    /// Sweeps every node as a source in parallel; calls `found(a, list)` once for each node `a`
    /// with the neighbours it decided (those above it by `(height, id)`), in no particular order.
    /// Returns the number of pairs walked.
    fn all_sources<C: Cmp>(
        &self,
        nodes: &[Node],
        criterion: Criterion,
        found: &(impl Fn(usize, &[u32]) + Sync),
    ) -> u64 {
        let plan = sweep::Sweep::new(self, nodes, criterion);
        let walked = AtomicU64::new(0);
        (0..nodes.len())
            .into_par_iter()
            .for_each_init(sweep::scratch, |(bins, result), a| {
                plan.source::<C>(a, bins, result);
                found(a, &result.visible);
                walked.fetch_add(result.walked, Ordering::Relaxed);
            });
        walked.into_inner()
    }

    /// A node with, per direction octant, a lower bound of the terrain at the first crossing.
    fn end(&self, (r, c): Node) -> End {
        let (rows, cols) = (self.rows as i64, self.cols as i64);
        let (r, c) = (r as i64, c as i64);
        let z = self.height((r as u32, c as u32));
        let at = |rr: i64, cc: i64| {
            if (0..rows).contains(&rr) && (0..cols).contains(&cc) {
                Some(self.height((rr as u32, cc as u32)))
            } else {
                None
            }
        };
        let mut first = [z; 8];
        for (k, slot) in first.iter_mut().enumerate() {
            let (s1, s2) = (
                if k & 2 == 0 { 1 } else { -1 },
                if k & 1 == 0 { 1 } else { -1 },
            );
            // Octant k: see End::octant. The first crossing of a segment leaving (r, c) lies
            // between these two grid points (on the column or row line one step away).
            let pair = if k < 4 {
                [at(r, c + s1), at(r + s2, c + s1)]
            } else {
                [at(r + s1, c), at(r + s1, c + s2)]
            };
            // Both outside: no segment leaves in this octant, the value is never read.
            if let Some(m) = pair.into_iter().flatten().reduce(f32::min) {
                *slot = m;
            }
        }
        End {
            r,
            c,
            z: z as f64,
            first,
        }
    }

    fn dispatch(
        &self,
        nodes: &[Node],
        criterion: Criterion,
        algorithm: Algorithm,
        simd: Option<Simd>,
        found: &(impl Fn(usize, &[u32]) + Sync),
    ) -> PairStats {
        let n = nodes.len() as u64;
        let pairs = n * n.saturating_sub(1) / 2;
        // Auto runs the lanes on every 8/16-bit field (whatever the density), else resolves.
        let lean = matches!(algorithm, Algorithm::Auto | Algorithm::Lanes)
            .then(|| lanes::Lean::new(self))
            .flatten();
        let algorithm = match (&lean, algorithm) {
            (Some(_), _) => Algorithm::Lanes,
            (None, a) => a.resolve(nodes.len(), self.rows, self.cols),
        };
        if algorithm == Algorithm::Lanes {
            if let Some(lean) = lean {
                let simd = match simd.unwrap_or_else(Simd::detect) {
                    Simd::Avx2 if lean.lanes_exact() => Simd::Avx2,
                    _ => Simd::Scalar,
                };
                let walked = self.all_pairs_lanes(&lean, nodes, criterion, simd, found);
                return PairStats {
                    algorithm,
                    pairs,
                    pairs_certified: pairs - walked,
                    pairs_walked: walked,
                    simd: Some(simd),
                };
            }
        }
        // Lanes on a field of other heights: the pairwise walk, reported as such.
        let algorithm = if algorithm == Algorithm::Lanes {
            Algorithm::Pairwise
        } else {
            algorithm
        };
        let walked = match (algorithm, self.plain) {
            (Algorithm::Sweep, true) => self.all_sources::<Plain>(nodes, criterion, found),
            (Algorithm::Sweep, false) => self.all_sources::<Robust>(nodes, criterion, found),
            (_, true) => self.all_pairs::<Plain>(nodes, criterion, found),
            (_, false) => self.all_pairs::<Robust>(nodes, criterion, found),
        };
        PairStats {
            algorithm,
            pairs,
            pairs_certified: pairs - walked,
            pairs_walked: walked,
            simd: None,
        }
    }

    /// The visibility network over `nodes` (checked: inside the field, distinct), by the fastest
    /// algorithm for the node set ([`Algorithm::Auto`]).
    pub fn network(&self, nodes: &[Node], criterion: Criterion) -> Result<Csr, VisibilityError> {
        Ok(self.network_with(nodes, criterion, Algorithm::Auto)?.0)
    }

    /// The visibility network over `nodes` by `algorithm`, with how its pairs were decided. Memory:
    /// the edges (as neighbour lists, then CSR) plus per thread the sweep's bins.
    pub fn network_with(
        &self,
        nodes: &[Node],
        criterion: Criterion,
        algorithm: Algorithm,
    ) -> Result<(Csr, PairStats), VisibilityError> {
        self.network_with_simd(nodes, criterion, algorithm, None)
    }

    /// [`Terrain::network_with`] with the vector level of [`Algorithm::Lanes`] given (`None`:
    /// detected, [`Simd::detect`]); a level the CPU lacks, or AVX2 on a field whose heights and
    /// spans `i32` cannot hold exactly, runs the portable path.
    pub fn network_with_simd(
        &self,
        nodes: &[Node],
        criterion: Criterion,
        algorithm: Algorithm,
        simd: Option<Simd>,
    ) -> Result<(Csr, PairStats), VisibilityError> {
        validate(nodes, self.rows, self.cols)?;
        let lists: Vec<std::sync::Mutex<Vec<u32>>> = (0..nodes.len())
            .map(|_| std::sync::Mutex::new(Vec::new()))
            .collect();
        let stats = self.dispatch(nodes, criterion, algorithm, simd, &|u, list| {
            *lists[u].lock().expect("no panics while holding the lock") = list.to_vec();
        });
        let lists: Vec<Vec<u32>> = lists
            .into_iter()
            .map(|m| m.into_inner().expect("no panics while holding the lock"))
            .collect();
        Ok((Csr::from_neighbour_lists(&lists), stats))
    }

    /// Degrees and edge count of the visibility network over `nodes`, in O(n) memory.
    pub fn counts(&self, nodes: &[Node], criterion: Criterion) -> Result<Counts, VisibilityError> {
        Ok(self.counts_with(nodes, criterion, Algorithm::Auto)?.0)
    }

    /// Degrees and edge count by `algorithm`, with how the pairs were decided; O(nodes + field)
    /// memory.
    pub fn counts_with(
        &self,
        nodes: &[Node],
        criterion: Criterion,
        algorithm: Algorithm,
    ) -> Result<(Counts, PairStats), VisibilityError> {
        self.counts_with_simd(nodes, criterion, algorithm, None)
    }

    /// [`Terrain::counts_with`] with the vector level of [`Algorithm::Lanes`] given (see
    /// [`Terrain::network_with_simd`]).
    pub fn counts_with_simd(
        &self,
        nodes: &[Node],
        criterion: Criterion,
        algorithm: Algorithm,
        simd: Option<Simd>,
    ) -> Result<(Counts, PairStats), VisibilityError> {
        validate(nodes, self.rows, self.cols)?;
        let degrees: Vec<AtomicU32> = (0..nodes.len()).map(|_| AtomicU32::new(0)).collect();
        let edges = AtomicU64::new(0);
        let stats = self.dispatch(nodes, criterion, algorithm, simd, &|u, list| {
            degrees[u].fetch_add(list.len() as u32, Ordering::Relaxed);
            for &v in list {
                degrees[v as usize].fetch_add(1, Ordering::Relaxed);
            }
            edges.fetch_add(list.len() as u64, Ordering::Relaxed);
        });
        let counts = Counts {
            degrees: degrees.into_iter().map(AtomicU32::into_inner).collect(),
            edges: edges.into_inner(),
        };
        Ok((counts, stats))
    }
}

/// The 3D visibility network of `z` over `nodes` (see the module docs for the definition).
pub fn visibility_network(
    z: &Array2<f32>,
    nodes: &[Node],
    criterion: Criterion,
) -> Result<Csr, VisibilityError> {
    Terrain::new(z)?.network(nodes, criterion)
}

/// Degrees and edge count of the 3D visibility network of `z` over `nodes`, storing no edge.
pub fn visibility_counts(
    z: &Array2<f32>,
    nodes: &[Node],
    criterion: Criterion,
) -> Result<Counts, VisibilityError> {
    Terrain::new(z)?.counts(nodes, criterion)
}
