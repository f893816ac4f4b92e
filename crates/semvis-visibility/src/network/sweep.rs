//! The per-source sweep: one shared set of certified bounds per source and octant instead of one
//! line walk per pair.
//!
//! # The identity
//! Fix the lower end `a` of a pair (pairs are decided once, from the end that is lower by
//! `(height, id)`) and one octant, in view coordinates: columns `k = 1, 2, ...` steps away in
//! direction `sx`, rows `j` with `0 <= j <= k` steps away in direction `sy`. Every segment from `a`
//! to a target `b` at `(j_b, k_b)` has the direction `u = j_b / k_b`, and it crosses the column line
//! `k` (`1 <= k < k_b`) at the row offset `u k`, between the pixels at offsets `floor(u k)` and
//! `ceil(u k)`. Its row crossings lie in strips `(k - 1, k)` with `2 <= k < k_b` (a segment with
//! `|u| <= 1` crosses no row line inside its first or last strip) and interpolate two pixels that
//! are on those same column lines at the rows the segment touches there.
//!
//! # Bins
//! The octant's directions `u` in `[0, 1]` are cut into bins; while `k` is in `[2^m, 2^(m + 1))`
//! there are `B = 2^(m + 1)` bins of width `1 / B`, so a bin covers less than one row of every
//! column it meets, and each bin splits in two when `k` doubles (the halves inherit its bounds,
//! which hold for every segment in the bin). At column `k`, bin `i` covers the pixels at row offsets
//! `floor(i k / B) ..= ceil((i + 1) k / B)`; their minimum `lo` and maximum `hi` bound every
//! terrain height (interpolated or not) that a segment in the bin meets on column line `k`, and so
//! also (by the weighted-mediant argument above) on the row lines next to it. Per bin the sweep
//! keeps the steepest lower bound `(lo - Z_a) / k` over the columns passed, the steepest upper
//! bound `(hi - Z_a) / k` with its column `t`, and the steepest upper bound of all other columns
//! (the rest). A target `b` in the bin at column `k_b` is then:
//! - blocked when `(Z_b - Z_a) / k_b <= (lo - Z_a) / k` for the stored lower bound (the crossing at
//!   column `k` is at or above the segment; ties block);
//! - visible when its slope is above the steepest upper bound (every crossing is strictly below);
//! - when it is above the rest's bound only: decided by the walk's exact tests of the two strips
//!   beside column `t` (its column crossing and the row crossings next to it are the only
//!   crossings that can reach the segment);
//! - otherwise decided by the exact pairwise walk.
//!
//! Slopes are kept as f64 with their pixel and column; a comparison is taken from the slopes only
//! when they differ by more than the rounding of either (`8 EPSILON` relative), and a near tie of
//! the lower bound is decided exactly by the walk's own `h k_b >= Z_a (k_b - k) + Z_b k` with integer
//! weights ([`Cmp`]); the strip tests and the walk are the pairwise algorithm's. So the sweep gives
//! exactly the pairwise answers, for float fields too. A bin closes when its lower bound is above
//! `(T - Z_a) / (k + 1)`, `T` the highest node beyond column `k`: every later target in it is
//! blocked, so it is neither read nor enumerated again; the octant ends when every bin is closed or
//! no higher node is left beyond. A source over terrain below it closes nothing and has few targets:
//! once its bin updates outnumber its targets [`SWEEP_COST_RATIO`] to one (after [`SWEEP_SLACK`]),
//! it stops updating and walks the rest of the octant, still skipping closed bins and using the
//! lower bounds (which stay valid; the upper bounds do not). The horizontal criterion is the same
//! sweep with the segment flat at `Z_a`: blocked when a stored `lo >= Z_a`, visible when every
//! stored `hi < Z_a`.

use super::{End, Terrain};
use crate::exact::Cmp;
use crate::nodes::Node;
use crate::series::Criterion;

/// A sweep stops updating its bins once it has made this many bin updates per target met (plus
/// [`SWEEP_SLACK`]): an update costs about a tenth of a walked pair (measured on the Zeiss
/// micrographs' extrema).
const SWEEP_COST_RATIO: u64 = 8;

/// Bin updates an octant may always make before the cost test applies.
const SWEEP_SLACK: u64 = 4096;

/// Nodes of one view sorted by column, then row: the targets of a column in a row range are a
/// binary search away.
struct ViewNodes {
    /// `start[c]..start[c + 1]` indexes the nodes of view column `c`.
    start: Vec<u32>,
    /// View rows, ascending within a column.
    rows: Vec<u32>,
    /// Node ids, parallel to `rows`.
    ids: Vec<u32>,
    /// `after[c]`: the highest node height in view columns `> c` (-inf if none).
    after: Vec<f32>,
    /// `before[c]`: the highest node height in view columns `< c` (-inf if none).
    before: Vec<f32>,
}

impl ViewNodes {
    fn new(positions: impl Iterator<Item = (u32, u32)>, heights: &[f32], cols: usize) -> Self {
        let mut order: Vec<(u32, u32, u32)> = positions
            .enumerate()
            .map(|(id, (r, c))| (c, r, id as u32))
            .collect();
        order.sort_unstable();
        let mut start = vec![0u32; cols + 1];
        let mut col_max = vec![f32::NEG_INFINITY; cols];
        for &(c, _, id) in &order {
            start[c as usize + 1] += 1;
            col_max[c as usize] = col_max[c as usize].max(heights[id as usize]);
        }
        for c in 0..cols {
            start[c + 1] += start[c];
        }
        let mut after = vec![f32::NEG_INFINITY; cols];
        for c in (0..cols.saturating_sub(1)).rev() {
            after[c] = after[c + 1].max(col_max[c + 1]);
        }
        let mut before = vec![f32::NEG_INFINITY; cols];
        for c in 1..cols {
            before[c] = before[c - 1].max(col_max[c - 1]);
        }
        ViewNodes {
            start,
            rows: order.iter().map(|o| o.1).collect(),
            ids: order.iter().map(|o| o.2).collect(),
            after,
            before,
        }
    }

    /// Index range of the nodes of column `c` with rows in `lo..=hi`.
    #[inline]
    fn range(&self, c: usize, lo: u32, hi: u32) -> std::ops::Range<usize> {
        let (s, e) = (self.start[c] as usize, self.start[c + 1] as usize);
        let rows = &self.rows[s..e];
        let a = rows.partition_point(|&r| r < lo);
        let b = rows.partition_point(|&r| r <= hi);
        s + a..s + b
    }
}

/// The bounds of one bin of directions, as floating-point slopes `(h - Z_a) / k` (heights `h`
/// for the horizontal criterion) with the column that gave each. A slope carries a relative
/// rounding error below `4 * EPSILON`, so a comparison is taken from the slopes only when they
/// differ by more than [`clearly_greater`]'s margin; a near tie is decided exactly from the pixel
/// height and column kept beside the slope, or left to the walk.
#[derive(Clone, Copy)]
struct Bin {
    /// The steepest lower bound over the columns passed, its pixel height and column step.
    lo: f64,
    lo_h: f32,
    lo_k: u32,
    /// The steepest upper bound and its column step.
    top: f64,
    top_k: u32,
    /// The steepest upper bound of every other column.
    rest: f64,
}

const FRESH: Bin = Bin {
    lo: f64::NEG_INFINITY,
    lo_h: 0.0,
    lo_k: 0,
    top: f64::NEG_INFINITY,
    top_k: 0,
    rest: f64::NEG_INFINITY,
};

/// Whether `x > y` holds however the two slopes were rounded (each within `4 * EPSILON`
/// relative); `y` may be -inf.
#[inline(always)]
fn clearly_greater(x: f64, y: f64) -> bool {
    y == f64::NEG_INFINITY || x - y > 8.0 * f64::EPSILON * (x.abs() + y.abs())
}

/// What one source's sweep found: its visible higher targets and how many it walked.
#[derive(Default)]
pub(super) struct SourceResult {
    pub visible: Vec<u32>,
    pub walked: u64,
}

/// Prepared node tables for sweeping every source of one node set.
pub(super) struct Sweep<'t> {
    terrain: &'t Terrain,
    nodes: &'t [Node],
    heights: Vec<f32>,
    ends: Vec<End>,
    views: [ViewNodes; 2],
    /// `inverse[k] = 1 / k` (`inverse[0]` unused).
    inverse: Vec<f64>,
    horizontal: bool,
    criterion: Criterion,
}

impl<'t> Sweep<'t> {
    pub(super) fn new(terrain: &'t Terrain, nodes: &'t [Node], criterion: Criterion) -> Self {
        let heights: Vec<f32> = nodes.iter().map(|&p| terrain.height(p)).collect();
        let views = [
            ViewNodes::new(nodes.iter().copied(), &heights, terrain.cols),
            ViewNodes::new(nodes.iter().map(|&(r, c)| (c, r)), &heights, terrain.rows),
        ];
        Sweep {
            terrain,
            nodes,
            heights,
            ends: nodes.iter().map(|&p| terrain.end(p)).collect(),
            inverse: (0..=terrain.rows.max(terrain.cols))
                .map(|k| 1.0 / k.max(1) as f64)
                .collect(),
            views,
            horizontal: criterion == Criterion::Horizontal,
            criterion,
        }
    }

    /// Whether `b` is decided from `a` (`a` is the lower end by `(height, id)`).
    #[inline(always)]
    fn is_higher(&self, a: usize, b: usize) -> bool {
        let (za, zb) = (self.heights[a], self.heights[b]);
        zb > za || (zb == za && b > a)
    }

    /// Every higher target of source `a` that it sees, in no particular order.
    pub(super) fn source<C: Cmp>(&self, a: usize, bins: &mut Scratch, out: &mut SourceResult) {
        out.visible.clear();
        out.walked = 0;
        let (r, c) = self.nodes[a];
        for view in 0..2 {
            let (vr, vc) = if view == 0 { (r, c) } else { (c, r) };
            for sx in [1i64, -1] {
                for sy in [1i64, -1] {
                    self.octant::<C>(a, view, vr as i64, vc as i64, sx, sy, bins, out);
                }
            }
        }
    }

    /// One octant of source `a` (view coordinates `(vr, vc)`).
    #[allow(clippy::too_many_arguments)]
    fn octant<C: Cmp>(
        &self,
        a: usize,
        view: usize,
        vr: i64,
        vc: i64,
        sx: i64,
        sy: i64,
        scratch: &mut Scratch,
        out: &mut SourceResult,
    ) {
        let v = &self.terrain.views[view];
        let (vrows, vcols) = ((v.z.len() / v.cols.max(1)) as i64, v.cols as i64);
        // Column c of this view, contiguous: row c of the other view.
        let t = &self.terrain.views[1 - view].z;
        let vn = &self.views[view];
        let za32 = self.heights[a];
        let za = za32 as f64;
        let k_max = if sx > 0 { vcols - 1 - vc } else { vc };
        // Rows j = 0 of the negative-row octants and j = k of view 1 belong to other octants.
        let j_min = if sy < 0 { 1 } else { 0 };
        let j_off_top = if view == 1 { 1 } else { 0 };
        let Scratch { bins, open, next } = scratch;
        bins.clear();
        bins.extend([FRESH; 2]);
        open.clear();
        open.extend([0, 1]);
        let mut level = 1u32; // B = 2^level bins of directions
                              // Bin updates so far, and higher targets met: when the sweep costs more than walking would
                              // (a high source over terrain below it: no bin closes, few targets), it stops updating and
                              // the rest of the octant is walked, still skipping closed bins and using the lower bounds,
                              // which stay valid (the upper bounds do not).
        let (mut spent, mut served) = (0u64, 0u64);
        let mut sweeping = true;
        for k in 1..=k_max {
            if sweeping && k == 1 << level {
                // Split every bin into two halves that inherit its bounds.
                let old = bins.len();
                bins.resize(2 * old, FRESH);
                next.clear();
                for &i in open.iter() {
                    let i = i as usize;
                    next.extend([2 * i as u32, 2 * i as u32 + 1]);
                }
                for &i in open.iter().rev() {
                    let i = i as usize;
                    bins[2 * i] = bins[i];
                    bins[2 * i + 1] = bins[i];
                }
                std::mem::swap(open, next);
                level += 1;
            }
            let col = (vc + sx * k) as usize;
            served += self.targets::<C>(
                a,
                vn,
                col,
                (view, vr, vc, sx, sy),
                (k, level),
                (j_min, k - j_off_top),
                (bins, open, sweeping),
                out,
            );
            // The highest node left beyond this column: nothing higher than `a`, nothing to do.
            let beyond = if sx > 0 {
                vn.after[col]
            } else {
                vn.before[col]
            };
            if beyond < za32 {
                return;
            }
            if !sweeping {
                continue;
            }
            spent += open.len() as u64;
            if spent > SWEEP_COST_RATIO * served + SWEEP_SLACK {
                sweeping = false;
                continue;
            }
            let cz = &t[col * vrows as usize..(col + 1) * vrows as usize];
            // A bin whose lower bound is above this closes: every node beyond is blocked in it.
            let close_at = self.slope(beyond, za, k + 1);
            let mut kept = 0;
            for o in 0..open.len() {
                let i = open[o] as usize;
                let j_lo = ((i as i64) * k) >> level;
                let j_up = (((i as i64 + 1) * k) + (1 << level) - 1) >> level;
                let (r0, r1) = if sy > 0 {
                    (vr + j_lo, (vr + j_up).min(vrows - 1))
                } else {
                    ((vr - j_up).max(0), vr - j_lo)
                };
                if r0 > r1 {
                    continue; // the bin has left the field
                }
                // A bin covers less than one row of the column, so at most three pixels.
                let (r0, r1) = (r0 as usize, r1 as usize);
                let (p0, p1, p2) = (cz[r0], cz[(r0 + 1).min(r1)], cz[r1]);
                let lo = p0.min(p1).min(p2);
                let hi = p0.max(p1).max(p2);
                if self.update(&mut bins[i], (lo, hi), za, k, close_at) {
                    open[kept] = i as u32;
                    kept += 1;
                }
            }
            open.truncate(kept);
            if open.is_empty() {
                return;
            }
        }
    }

    /// Decides the higher targets of source `a` on view column `col` (`k` steps away, row offsets
    /// `j_min..=j_max` in direction `sy` from row `vr`) that lie in open bins; returns how many.
    /// `bounds` are the bins, the open ones, and whether the upper bounds are current.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn targets<C: Cmp>(
        &self,
        a: usize,
        vn: &ViewNodes,
        col: usize,
        (view, vr, vc, sx, sy): (usize, i64, i64, i64, i64),
        (k, level): (i64, u32),
        (j_min, j_max): (i64, i64),
        (bins, open, upper_valid): (&[Bin], &[u32], bool),
        out: &mut SourceResult,
    ) -> u64 {
        if j_max < j_min || vn.start[col] == vn.start[col + 1] {
            return 0;
        }
        let mut met = 0;
        // Runs of consecutive open bins: their targets are one binary search away.
        let mut o = 0;
        while o < open.len() {
            let i0 = open[o] as i64;
            let mut i1 = i0;
            while o + 1 < open.len() && open[o + 1] as i64 == i1 + 1 {
                o += 1;
                i1 += 1;
            }
            o += 1;
            // Offsets j with i0 <= j B / k <= i1 + 1.
            let lo_j = ((i0 * k + (1 << level) - 1) >> level).max(j_min);
            let hi_j = (((i1 + 1) * k) >> level).min(j_max);
            if lo_j > hi_j {
                continue;
            }
            let (r0, r1) = if sy > 0 {
                (vr + lo_j, vr + hi_j)
            } else {
                (vr - hi_j, vr - lo_j)
            };
            if r1 < 0 {
                continue;
            }
            for idx in vn.range(col, r0.max(0) as u32, r1 as u32) {
                let b = vn.ids[idx] as usize;
                if !self.is_higher(a, b) {
                    continue;
                }
                met += 1;
                if k == 1 {
                    out.visible.push(b as u32); // no crossing between 8-neighbours
                    continue;
                }
                let j = sy * (vn.rows[idx] as i64 - vr);
                // A direction on the boundary of two bins lies in both.
                let i = ((j << level) / k).min(i1) as usize;
                match self.decide::<C>(
                    &bins[i],
                    (a, b),
                    (view, vr, vc, sx, sy),
                    (j, k),
                    upper_valid,
                ) {
                    Some(true) => out.visible.push(b as u32),
                    Some(false) => {}
                    None => {
                        if End::first_crossings_block::<C>(
                            &self.ends[a],
                            &self.ends[b],
                            self.horizontal,
                        ) {
                            continue;
                        }
                        out.walked += 1;
                        if self
                            .terrain
                            .los::<C>(self.nodes[a], self.nodes[b], self.criterion)
                        {
                            out.visible.push(b as u32);
                        }
                    }
                }
            }
        }
        met
    }

    /// The slope `(h - za) / k` of a pixel height `h` at column step `k` from `za` (the height
    /// itself for the horizontal criterion), within `4 * EPSILON` relative.
    #[inline(always)]
    fn slope(&self, h: f32, za: f64, k: i64) -> f64 {
        if self.horizontal {
            h as f64
        } else {
            (h as f64 - za) * self.inverse[k as usize]
        }
    }

    /// The bin's verdict on the target `b` at `(j, k)` from `a`: `Some(false)` blocked,
    /// `Some(true)` visible, `None` undecided. Blocked when the lower bound blocks; when the upper
    /// bound of every column but the steepest is below the segment, the crossings that can block
    /// are next to that column, and the walk's exact strip tests decide them.
    #[inline(always)]
    fn decide<C: Cmp>(
        &self,
        bin: &Bin,
        (a, b): (usize, usize),
        seg_at: (usize, i64, i64, i64, i64),
        (j, k): (i64, i64),
        upper: bool,
    ) -> Option<bool> {
        let za = self.heights[a] as f64;
        let zb = self.heights[b] as f64;
        // Every open bin holds the bounds of column 1 at least (targets start at column 2).
        let sb = if self.horizontal {
            za // the segment is flat at the lower end's height
        } else {
            self.slope(self.heights[b], za, k)
        };
        let blocked = if self.horizontal {
            bin.lo >= sb // exact: both are heights
        } else if clearly_greater(bin.lo, sb) {
            true
        } else if clearly_greater(sb, bin.lo) {
            false
        } else {
            let (kb, kl) = (k as f64, bin.lo_k as f64);
            C::ge(bin.lo_h as f64, kb, 0.0, 0.0, za, kb - kl, zb, kl)
        };
        if blocked {
            return Some(false);
        }
        let above = |bound: f64| {
            if self.horizontal {
                bound < sb
            } else {
                clearly_greater(sb, bound)
            }
        };
        if !upper || !above(bin.rest) {
            return None;
        }
        if above(bin.top) {
            return Some(true);
        }
        // Only column top_k's bound reaches the segment: test the strips on both sides of it (the
        // row crossings there and the column crossings at top_k and top_k + 1).
        let (view, vr, vc, sx, sy) = seg_at;
        let v = &self.terrain.views[view];
        let (sa, sb) = if self.horizontal { (za, za) } else { (za, zb) };
        let seg = super::Seg {
            ra: vr,
            ca: vc,
            d: k,
            e: j,
            sx,
            sy,
            row_step: sy * v.cols as i64,
            za: sa,
            zb: sb,
        };
        let m = bin.top_k as i64;
        let mut w = v.walk_at(&seg, m - 1);
        let blocked =
            v.strip_blocks::<C>(&seg, &mut w) || (m + 1 < k && v.strip_blocks::<C>(&seg, &mut w));
        Some(!blocked)
    }

    /// Adds column step `k`'s pixel range `[lo, hi]` to the bin's bounds; false when the bin closes
    /// (its lower bound is clearly above `close_at`, the slope of the highest node beyond).
    #[inline(always)]
    fn update(&self, bin: &mut Bin, (lo, hi): (f32, f32), za: f64, k: i64, close_at: f64) -> bool {
        // Selects, not branches: whether a column raises a bound is data, not pattern.
        let sl = self.slope(lo, za, k);
        let up = sl > bin.lo;
        bin.lo = if up { sl } else { bin.lo };
        bin.lo_h = if up { lo } else { bin.lo_h };
        bin.lo_k = if up { k as u32 } else { bin.lo_k };
        let sh = self.slope(hi, za, k);
        let up = sh > bin.top;
        bin.rest = if up { bin.top } else { bin.rest.max(sh) };
        bin.top = if up { sh } else { bin.top };
        bin.top_k = if up { k as u32 } else { bin.top_k };
        if self.horizontal {
            bin.lo < za
        } else {
            !clearly_greater(bin.lo, close_at)
        }
    }
}

/// Scratch space of one thread: the bins of an octant and the list of open ones.
#[derive(Default)]
pub(super) struct Scratch {
    bins: Vec<Bin>,
    open: Vec<u32>,
    next: Vec<u32>,
}

/// Scratch space and result buffer of one thread.
pub(super) fn scratch() -> (Scratch, SourceResult) {
    (Scratch::default(), SourceResult::default())
}
