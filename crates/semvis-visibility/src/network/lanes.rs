//! The lean, lane-parallel exact walk ([`Algorithm::Lanes`](super::Algorithm::Lanes)).
//!
//! Same pairs and the same strip tests as the pairwise walk, in a leaner form:
//!
//! - the field and its transpose as 8- or 16-bit heights, one array (the transpose after the
//!   field), when the heights are integers in `0..=65535` or lift to them exactly by an offset and
//!   a power-of-two factor (`Lean::new`: block means of micrographs do); other fields are walked
//!   by the pairwise walk;
//! - every strip test `Z0 w0 + Z1 w1 >= Za wa + Zb wb` in integers: `i64` in the portable path
//!   (exact for any such field: products below `2^16 * 2^24`), `i32` in the AVX2 lanes when
//!   `2 max(Z) max(rows, cols) < 2^31` (so every 8-bit field, and 16-bit fields up to 16,383
//!   pixels a side), else the portable path;
//! - before any walk, per source and eight targets at a time (AVX2; the same tests scalar
//!   elsewhere): the first-crossing prefilter from both ends and, for node sets of
//!   [`NEAR_MIN_NODES`](super::NEAR_MIN_NODES) or more, the near-end horizons of both ends
//!   (module `near`); survivors are packed into the source's candidate list;
//! - segments of more than 64 steps first test three probe strips (half, quarters);
//! - each walk alternates ends: a cursor from the lower end and one from the higher end, one strip
//!   each in turn, until every strip of the segment is tested (blocking is found near either end
//!   early, and a visible pair costs its length once);
//! - AVX2: eight pairs at a time, one per 32-bit lane, each lane's two cursors swapped every
//!   step; a decided lane is refilled from the queue of the source's surviving pairs. The pixel
//!   loads are gathers.
//!
//! Only the order of the tests differs from the pairwise walk, and the certificates claim
//! "blocked" only where a strip test would; each test and its tie rule (a crossing at exactly the
//! segment's height blocks) are the same, so the edge set is identical (property tests in
//! `tests/lanes.rs`). No pyramid: long visible walks cost their length in lean strips, which on
//! the Zeiss 1k extrema is cheaper than the pyramid walk's skips (see `PROFILE.md`).

use super::near::{self, Horizons};
use super::{End, Terrain};
use crate::exact::Plain;
use crate::nodes::Node;
use crate::series::Criterion;

/// The vector level the lanes run at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Simd {
    /// AVX2, eight `i32` lanes.
    Avx2,
    /// The portable scalar walk (`i64`).
    Scalar,
}

impl Simd {
    /// `"avx2"` or `"scalar"`, as in `SEMVIS_SIMD` and `network --json`.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Avx2 => "avx2",
            Simd::Scalar => "scalar",
        }
    }

    /// The best level this CPU has, or the one `SEMVIS_SIMD` (`avx2` or `scalar`) forces; a
    /// forced level the CPU lacks falls back to `scalar`.
    pub fn detect() -> Simd {
        let forced = std::env::var("SEMVIS_SIMD").ok();
        let avx2 = avx2_available();
        match forced.as_deref().map(str::trim) {
            Some("scalar") => Simd::Scalar,
            _ if avx2 => Simd::Avx2,
            _ => Simd::Scalar,
        }
    }
}

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Heights as the lanes read them: bytes when every height fits one (a quarter of the cache
/// footprint of `i32`), else 16-bit words; four bytes of padding after the last, so a 32-bit
/// load at any height stays inside.
pub(super) enum Heights {
    /// 8-bit heights.
    U8(Vec<u8>),
    /// 16-bit heights.
    U16(Vec<u16>),
}

/// A height read as an integer.
pub(super) trait Height: Copy {
    fn get(self) -> i64;
}

impl Height for u8 {
    #[inline(always)]
    fn get(self) -> i64 {
        self as i64
    }
}

impl Height for u16 {
    #[inline(always)]
    fn get(self) -> i64 {
        self as i64
    }
}

/// The integer copy of a terrain's two views.
pub(super) struct Lean {
    /// The field (row-major), then its transpose.
    z: Heights,
    /// Where the transpose starts in `z`.
    transpose_at: usize,
    rows: usize,
    cols: usize,
    /// Whether `i32` arithmetic is exact for every pair (`2 max(Z) max(rows, cols) < 2^31`).
    i32_exact: bool,
    /// The highest height.
    max_z: i64,
    /// The copy's heights are `(z - offset) * scale` of the terrain's (`scale` a power of two):
    /// exact, and visibility is unchanged by adding a constant and by a positive factor.
    offset: f64,
    scale: f64,
}

impl Lean {
    /// The integer copy of `t`'s views, or `None` when no `(z - min) * 2^k`, `k <= 16`, makes
    /// every height an integer in `0..=65535` (so 8- and 16-bit micrographs, and their block means
    /// over whole pixels or fractions of a power of two, e.g. a 2048-pixel side resampled to
    /// 1280: multiples of 1/64).
    pub(super) fn new(t: &Terrain) -> Option<Lean> {
        let field = &t.views[0].z;
        let (lo, hi) = field.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| {
            (a.min(v as f64), b.max(v as f64))
        });
        let lo = if field.is_empty() { 0.0 } else { lo };
        let scale_for = |offset: f64| {
            (0..=16).map(|k| (1u32 << k) as f64).find(|&scale| {
                (hi - offset) * scale <= 65535.0
                    && field
                        .iter()
                        .all(|&v| ((v as f64 - offset) * scale).fract() == 0.0)
            })
        };
        // 8/16-bit images keep their heights (offset 0); others are lifted from their lowest.
        // (Whatever lifts with offset 0 lifts from the lowest too: the rule is "from the lowest".)
        let (offset, scale) = match (lo >= 0.0).then(|| scale_for(0.0)).flatten() {
            Some(scale) => (0.0, scale),
            None => (lo, scale_for(lo)?),
        };
        // The lifted heights; `max_z` bounds them all.
        let lift = |v: f32| ((v as f64 - offset) * scale) as u32;
        let both = field.iter().chain(t.views[1].z.iter());
        let max_z = field.iter().map(|&v| lift(v)).max().unwrap_or(0) as i64;
        let z = if max_z <= 255 {
            Heights::U8(both.map(|&v| lift(v) as u8).chain([0; 4]).collect())
        } else {
            Heights::U16(both.map(|&v| lift(v) as u16).chain([0; 4]).collect())
        };
        let span = t.rows.max(t.cols) as i64;
        Some(Lean {
            transpose_at: field.len(),
            z,
            rows: t.rows,
            cols: t.cols,
            i32_exact: 2 * max_z * span < (1i64 << 31),
            max_z,
            offset,
            scale,
        })
    }

    /// A height of the terrain as the copy holds it (exact for the terrain's own heights).
    pub(super) fn lift(&self, v: f64) -> f64 {
        (v - self.offset) * self.scale
    }

    /// The height at `(r, c)`, or `None` outside the field.
    #[inline(always)]
    pub(super) fn height(&self, r: i64, c: i64) -> Option<i64> {
        if !(0..self.rows as i64).contains(&r) || !(0..self.cols as i64).contains(&c) {
            return None;
        }
        let i = r as usize * self.cols + c as usize;
        Some(match &self.z {
            Heights::U8(z) => z[i] as i64,
            Heights::U16(z) => z[i] as i64,
        })
    }

    /// The field (row-major) as `i32`, with its rows and columns.
    pub(super) fn field_i32(&self) -> (Vec<i32>, usize, usize) {
        let n = self.rows * self.cols;
        let z = match &self.z {
            Heights::U8(z) => z[..n].iter().map(|&v| v as i32).collect(),
            Heights::U16(z) => z[..n].iter().map(|&v| v as i32).collect(),
        };
        (z, self.rows, self.cols)
    }

    /// The highest height.
    pub(super) fn max_z(&self) -> i64 {
        self.max_z
    }

    /// Whether the AVX2 lanes may run on this field.
    pub(super) fn lanes_exact(&self) -> bool {
        self.i32_exact
    }
}

/// A pair as the lanes walk it: the segment from its lower end in view coordinates, the flat
/// index of each cursor's grid node in [`Lean::z`], and the cursors' start states.
#[derive(Debug, Clone, Copy)]
pub(super) struct LaneSeg {
    /// Column steps (the dominant axis), `>= 2`.
    d: i32,
    /// Row steps, `<= d`.
    e: i32,
    /// Column direction: +-1.
    sx: i32,
    /// Row direction times the view's row length.
    rs: i32,
    /// Heights of the lower and the higher end (both the lower for the horizontal criterion).
    za: i32,
    zb: i32,
    /// The forward cursor at step 0: flat index of the lower end.
    p0: i32,
    /// The backward cursor at step `d - 1`: row offset `q + f / d` and flat index.
    qb: i32,
    fb: i32,
    pb: i32,
}

impl LaneSeg {
    /// The segment of nodes `a` and `b` (distinct, more than one step apart), walked from the
    /// lower end as the pairwise walk does; `None` for neighbours (always joined).
    pub(super) fn new(lean: &Lean, a: Node, b: Node, criterion: Criterion) -> Option<LaneSeg> {
        let at = r_c_index(lean.cols);
        let height = |n: Node| match &lean.z {
            Heights::U8(z) => z[at(n)] as i32,
            Heights::U16(z) => z[at(n)] as i32,
        };
        let (za, zb) = (height(a), height(b));
        let (a, b, za, zb) = if za <= zb {
            (a, b, za, zb)
        } else {
            (b, a, zb, za)
        };
        let (za, zb) = if criterion == Criterion::Horizontal {
            (za, za)
        } else {
            (za, zb)
        };
        let (ra, ca, rb, cb) = (a.0 as i64, a.1 as i64, b.0 as i64, b.1 as i64);
        let (dx, dy) = (cb - ca, rb - ra);
        let sgn = |v: i64| if v < 0 { -1 } else { 1 };
        // View coordinates: the field for shallow segments, the transpose for steep ones.
        let (offset, width, ra, ca, d, e, sx, sy) = if dx.abs() >= dy.abs() {
            (
                0,
                lean.cols as i64,
                ra,
                ca,
                dx.abs(),
                dy.abs(),
                sgn(dx),
                sgn(dy),
            )
        } else {
            (
                lean.transpose_at as i64,
                lean.rows as i64,
                ca,
                ra,
                dy.abs(),
                dx.abs(),
                sgn(dy),
                sgn(dx),
            )
        };
        if d <= 1 {
            return None;
        }
        // Step d - 1: (d - 1) e = (e - 1) d + (d - e) for e > 0.
        let (qb, fb) = if e > 0 { (e - 1, d - e) } else { (0, 0) };
        Some(LaneSeg {
            d: d as i32,
            e: e as i32,
            sx: sx as i32,
            rs: (sy * width) as i32,
            za,
            zb,
            p0: (offset + ra * width + ca) as i32,
            qb: qb as i32,
            fb: fb as i32,
            pb: (offset + (ra + sy * qb) * width + ca + sx * (d - 1)) as i32,
        })
    }
}

/// Whether strip `i` (between column steps `i` and `i + 1`) of `s` blocks, from the cursor state
/// at step `i` (row offset `q + f / d`, flat index `p`); the same tests as the pairwise walk's
/// `strip_blocks`, in `i64`. Returns also the state at step `i + 1`.
#[inline(always)]
fn strip<T: Height>(z: &[T], s: &LaneSeg, i: i64, q: i64, f: i64, p: i64) -> (bool, i64, i64, i64) {
    let (d, e, sx, rs) = (s.d as i64, s.e as i64, s.sx as i64, s.rs as i64);
    let (za, zb) = (s.za as i64, s.zb as i64);
    let at = |p: i64| z[p as usize].get();
    let mut f1 = f + e;
    let mut q1 = q;
    let mut pc = p + sx;
    if f1 >= d {
        f1 -= d;
        q1 += 1;
        pc += rs;
        if f1 != 0 {
            let pr = p + rs;
            if at(pr) * f1 + at(pr + sx) * (d - f) >= za * (e - q1) + zb * q1 {
                return (true, q1, f1, pc);
            }
        }
    }
    let i1 = i + 1;
    if i1 < d {
        let h1 = if f1 == 0 { 0 } else { at(pc + rs) * f1 };
        if at(pc) * (d - f1) + h1 >= za * (d - i1) + zb * i1 {
            return (true, q1, f1, pc);
        }
    }
    (false, q1, f1, pc)
}

/// Segments longer than this get probes (see [`probes_block`]).
const PROBE_MIN_STEPS: i32 = 64;

/// Whether one of the strips at a half, a quarter and three quarters (and the odd eighths over
/// 256 steps, sixteenths over 1024) of a long segment blocks:
/// pairs left by the near-end certificates are blocked, if at all, far from both ends, and a
/// probe there settles many of them for the price of three strips instead of a walk of dozens.
fn probes_block(lean: &Lean, s: &LaneSeg) -> bool {
    if s.d <= PROBE_MIN_STEPS {
        return false;
    }
    match &lean.z {
        Heights::U8(z) => probes_block_in(z, s),
        Heights::U16(z) => probes_block_in(z, s),
    }
}

fn probes_block_in<T: Height>(z: &[T], s: &LaneSeg) -> bool {
    let (d, e) = (s.d as i64, s.e as i64);
    // Eighths as well on segments over 256 steps, sixteenths over 1024.
    let probes = match d / PROBE_MIN_STEPS as i64 {
        0..=3 => 3,
        4..=15 => 7,
        _ => 15,
    };
    [8, 4, 12, 2, 6, 10, 14, 1, 3, 5, 7, 9, 11, 13, 15][..probes]
        .iter()
        .any(|&k| {
            let i = k * d / 16;
            // The forward cursor's state at step i: row offset q + f / d = i e / d.
            let q = (i * e) / d;
            let f = i * e - q * d;
            let p = s.p0 as i64 + i * s.sx as i64 + q * s.rs as i64;
            strip(z, s, i, q, f, p).0
        })
}

/// The portable lean walk of one pair: alternating ends until a strip blocks (`false`) or every
/// strip is tested (`true`).
pub(super) fn sees_scalar<T: Height>(z: &[T], s: &LaneSeg) -> bool {
    let (d, e, sx, rs) = (s.d as i64, s.e as i64, s.sx as i64, s.rs as i64);
    let (mut lo, mut q, mut f, mut p) = (0i64, 0i64, 0i64, s.p0 as i64);
    let (mut hi, mut qb, mut fb, mut pb) = (d - 1, s.qb as i64, s.fb as i64, s.pb as i64);
    loop {
        let (blocks, q1, f1, p1) = strip(z, s, lo, q, f, p);
        if blocks {
            return false;
        }
        (q, f, p) = (q1, f1, p1);
        lo += 1;
        if lo > hi {
            return true;
        }
        if strip(z, s, hi, qb, fb, pb).0 {
            return false;
        }
        // Back one column step: undo `f + e` (and the row step when it wrapped).
        fb -= e;
        pb -= sx;
        if fb < 0 {
            fb += d;
            qb -= 1;
            pb -= rs;
        }
        hi -= 1;
        if lo > hi {
            return true;
        }
    }
}

/// The flat index of `(row, col)` in a field of `cols` columns.
fn r_c_index(cols: usize) -> impl Fn(Node) -> usize {
    move |(r, c)| r as usize * cols + c as usize
}

/// The portable lean walk of every pair of `segs`: visible `v` to `out`.
fn walk_scalar<T: Height>(z: &[T], segs: &[(u32, LaneSeg)], out: &mut Vec<u32>) {
    for (v, s) in segs {
        if sees_scalar(z, s) {
            out.push(*v);
        }
    }
}

/// Pushes to `cand` the targets `v` of `targets` (all `> u`) that neither certificate settles: the
/// first crossing from either end (no terrain read), then the near-end horizons of both ends.
/// The scalar form of [`candidates_at`], which calls it for what the vector form leaves.
fn candidates(
    near: Option<&Horizons>,
    nodes: &[Node],
    ends: &[End],
    u: usize,
    targets: std::ops::Range<usize>,
    criterion: Criterion,
    cand: &mut Vec<u32>,
) {
    let horizontal = criterion == Criterion::Horizontal;
    let a = &ends[u];
    let (nu, zu) = (nodes[u], a.z as i64);
    for v in targets {
        let b = &ends[v];
        if End::first_crossings_block::<Plain>(a, b, horizontal) {
            continue;
        }
        let Some(near) = near else {
            cand.push(v as u32);
            continue;
        };
        let zv = b.z as i64;
        let blocked = Horizons::slots(u, nu, v, nodes[v]).is_some_and(|(su, sv, d)| {
            // From the lower end toward the higher (horizontal: a level line at the lower
            // height), and from the higher end down (natural only).
            let ((sl, zl), (sh, zh)) = if zu <= zv {
                ((su, zu), (sv, zv))
            } else {
                ((sv, zv), (su, zu))
            };
            if horizontal {
                near.blocks(sl, d, zl, zl)
            } else {
                near.blocks(sl, d, zl, zh) || near.blocks(sh, d, zh, zl)
            }
        });
        if !blocked {
            cand.push(v as u32);
        }
    }
}

/// The nodes as the vector prefilter reads them: integer rows, columns and heights, and the
/// first-crossing heights per octant (`node * 8 + octant`).
pub(super) struct NodeTable {
    r: Vec<i32>,
    c: Vec<i32>,
    z: Vec<i32>,
    first: Vec<i32>,
    /// Whether the vector prefilter may run: every index and product fits `i32`, and the bin of
    /// `e / d` computed in `f32` is exact (`d < 2^19`).
    vector: bool,
}

impl NodeTable {
    /// The table of `ends` (integer heights: the lanes' fields) over a field of `rows x cols`.
    pub(super) fn new(ends: &[End], lean: &Lean) -> NodeTable {
        let span = lean.rows.max(lean.cols);
        NodeTable {
            r: ends.iter().map(|e| e.r as i32).collect(),
            c: ends.iter().map(|e| e.c as i32).collect(),
            z: ends.iter().map(|e| e.z as i32).collect(),
            first: ends
                .iter()
                .flat_map(|e| e.first.map(|f| f as i32))
                .collect(),
            vector: lean.i32_exact
                && span < 1 << 19
                && ends.len().saturating_mul(8 * near::BINS) < 1 << 31,
        }
    }
}

/// [`candidates`] at `simd`: the AVX2 prefilter where the CPU and the table allow it.
#[allow(clippy::too_many_arguments)]
pub(super) fn candidates_at(
    simd: Simd,
    table: &NodeTable,
    near: Option<&Horizons>,
    nodes: &[Node],
    ends: &[End],
    u: usize,
    targets: std::ops::Range<usize>,
    criterion: Criterion,
    cand: &mut Vec<u32>,
) {
    #[cfg(target_arch = "x86_64")]
    if simd == Simd::Avx2 && table.vector {
        let horizontal = criterion == Criterion::Horizontal;
        let range = targets.clone();
        // SAFETY: AVX2 was detected at run time; `table.vector` bounds every index and product.
        let done = unsafe {
            match near {
                Some(h) => avx2::candidates::<true>(table, h.words(), u, range, horizontal, cand),
                None => avx2::candidates::<false>(table, &[], u, range, horizontal, cand),
            }
        };
        candidates(near, nodes, ends, u, done..targets.end, criterion, cand);
        return;
    }
    let _ = (simd, table);
    candidates(near, nodes, ends, u, targets, criterion, cand);
}

/// Scratch of one thread's walks.
#[derive(Default)]
pub(super) struct Scratch {
    segs: Vec<(u32, LaneSeg)>,
}

/// Walks the pairs of node `u` with the targets `cand` (those [`candidates`] left) at `simd`;
/// pushes the visible ones, ascending, to `out` (cleared first).
#[allow(clippy::too_many_arguments)]
pub(super) fn decide(
    lean: &Lean,
    nodes: &[Node],
    u: usize,
    cand: &[u32],
    criterion: Criterion,
    simd: Simd,
    scratch: &mut Scratch,
    out: &mut Vec<u32>,
) {
    let segs = &mut scratch.segs;
    segs.clear();
    out.clear();
    for &v in cand {
        match LaneSeg::new(lean, nodes[u], nodes[v as usize], criterion) {
            Some(s) if !probes_block(lean, &s) => segs.push((v, s)),
            Some(_) => {}
            None => out.push(v), // neighbours
        }
    }
    match simd {
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 if lean.i32_exact => {
            // SAFETY: AVX2 was detected at run time (`Simd::detect`), and every index the
            // lanes load is inside `lean.z` (see `avx2::walk`).
            match &lean.z {
                Heights::U8(z) => unsafe { avx2::walk::<1, 0xff, 8>(z.as_ptr(), segs, out) },
                Heights::U16(z) => unsafe {
                    avx2::walk::<2, 0xffff, 16>(z.as_ptr() as *const u8, segs, out)
                },
            }
        }
        _ => match &lean.z {
            Heights::U8(z) => walk_scalar(z, segs, out),
            Heights::U16(z) => walk_scalar(z, segs, out),
        },
    }
    out.sort_unstable();
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::LaneSeg;
    use std::arch::x86_64::*;

    const LANES: usize = 8;

    /// For each mask of surviving lanes, the lane order that packs the survivors first.
    const PACK: [[i32; LANES]; 256] = {
        let mut t = [[0i32; LANES]; 256];
        let mut m = 0;
        while m < 256 {
            let (mut k, mut at) = (0, 0);
            while k < LANES {
                if m >> k & 1 == 1 {
                    t[m][at] = k as i32;
                    at += 1;
                }
                k += 1;
            }
            m += 1;
        }
        t
    };

    /// The first-crossing prefilter and the near-end horizons of `super::candidates` for source
    /// `u`, eight targets at a time, over the leading multiple of eight of `targets`; pushes the
    /// survivors to `cand` and returns where it stopped.
    ///
    /// # Safety
    /// The CPU must have AVX2 and `t.vector` must hold (indices, products and `f32` bins exact).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn candidates<const NEAR: bool>(
        t: &super::NodeTable,
        words: &[i32],
        u: usize,
        targets: std::ops::Range<usize>,
        horizontal: bool,
        cand: &mut Vec<u32>,
    ) -> usize {
        use super::near::{BINS, STEPS};
        let end = targets.start + (targets.end - targets.start) / LANES * LANES;
        cand.reserve(end - targets.start + LANES);
        let (ru, cu, zu) = (
            _mm256_set1_epi32(t.r[u]),
            _mm256_set1_epi32(t.c[u]),
            _mm256_set1_epi32(t.z[u]),
        );
        let first_u = _mm256_loadu_si256(t.first.as_ptr().add(8 * u) as *const __m256i);
        let table_u = _mm256_set1_epi32((u * 8 * BINS) as i32);
        let (zero, one, four) = (
            _mm256_setzero_si256(),
            _mm256_set1_epi32(1),
            _mm256_set1_epi32(4),
        );
        let (per_octant, per_node) = (
            _mm256_set1_epi32(BINS as i32),
            _mm256_set1_epi32(8 * BINS as i32),
        );
        let (bins, last_bin, steps) = (
            _mm256_set1_ps(BINS as f32),
            _mm256_set1_epi32(BINS as i32 - 1),
            _mm256_set1_epi32(STEPS as i32),
        );
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        // The octant of (sx, sy) = signs as 0/1 (negative = 1), as `End::octant`.
        let octant = |nx: __m256i, ny: __m256i, column_major: __m256i| {
            let wide = _mm256_add_epi32(_mm256_add_epi32(nx, nx), ny);
            let tall = _mm256_add_epi32(four, _mm256_add_epi32(_mm256_add_epi32(ny, ny), nx));
            _mm256_blendv_epi8(tall, wide, column_major)
        };
        let mut v0 = targets.start;
        while v0 < end {
            let r = _mm256_loadu_si256(t.r.as_ptr().add(v0) as *const __m256i);
            let c = _mm256_loadu_si256(t.c.as_ptr().add(v0) as *const __m256i);
            let z = _mm256_loadu_si256(t.z.as_ptr().add(v0) as *const __m256i);
            let v = _mm256_add_epi32(_mm256_set1_epi32(v0 as i32), lane);
            let (dx, dy) = (_mm256_sub_epi32(c, cu), _mm256_sub_epi32(r, ru));
            let (adx, ady) = (_mm256_abs_epi32(dx), _mm256_abs_epi32(dy));
            let (d, e) = (_mm256_max_epi32(adx, ady), _mm256_min_epi32(adx, ady));
            let column_major = _mm256_cmpgt_epi32(_mm256_add_epi32(adx, one), ady); // adx >= ady
            let ou = octant(
                _mm256_srli_epi32::<31>(dx),
                _mm256_srli_epi32::<31>(dy),
                column_major,
            );
            let ov = octant(
                _mm256_and_si256(_mm256_cmpgt_epi32(dx, zero), one),
                _mm256_and_si256(_mm256_cmpgt_epi32(dy, zero), one),
                column_major,
            );
            let (za, zb) = if horizontal {
                let m = _mm256_min_epi32(zu, z);
                (m, m)
            } else {
                (zu, z)
            };
            // First crossings: h d >= z_near (d - 1) + z_far, from u (first_u) and from v.
            let d1 = _mm256_sub_epi32(d, one);
            let fu = _mm256_permutevar8x32_epi32(first_u, ou);
            let fv = _mm256_i32gather_epi32::<4>(
                t.first.as_ptr(),
                _mm256_add_epi32(_mm256_slli_epi32::<3>(v), ov),
            );
            let pre_u = _mm256_cmpgt_epi32(
                _mm256_add_epi32(_mm256_mullo_epi32(za, d1), zb),
                _mm256_mullo_epi32(fu, d),
            );
            let pre_v = _mm256_cmpgt_epi32(
                _mm256_add_epi32(_mm256_mullo_epi32(zb, d1), za),
                _mm256_mullo_epi32(fv, d),
            );
            // Blocked where either test holds (not greater), for d >= 2.
            let long = _mm256_cmpgt_epi32(d, one);
            let pre = _mm256_and_si256(
                long,
                _mm256_xor_si256(_mm256_and_si256(pre_u, pre_v), _mm256_set1_epi32(-1)),
            );
            if !NEAR {
                let keep = !_mm256_movemask_ps(_mm256_castsi256_ps(pre)) & 0xff;
                push_lanes(cand, v, keep);
                v0 += LANES;
                continue;
            }
            // Near-end horizons, for d > STEPS: bin = floor(e BINS / d), exact in f32 here.
            let ratio = _mm256_div_ps(
                _mm256_mul_ps(_mm256_cvtepi32_ps(e), bins),
                _mm256_cvtepi32_ps(_mm256_max_epi32(d, one)),
            );
            let bin = _mm256_min_epi32(_mm256_cvttps_epi32(ratio), last_bin);
            let at_u = _mm256_add_epi32(
                table_u,
                _mm256_add_epi32(_mm256_mullo_epi32(ou, per_octant), bin),
            );
            let at_v = _mm256_add_epi32(
                _mm256_mullo_epi32(v, per_node),
                _mm256_add_epi32(_mm256_mullo_epi32(ov, per_octant), bin),
            );
            let wu = _mm256_i32gather_epi32::<4>(words.as_ptr(), at_u);
            let wv = _mm256_i32gather_epi32::<4>(words.as_ptr(), at_v);
            // The lower end's word and height first.
            let u_low = _mm256_cmpgt_epi32(_mm256_add_epi32(z, one), zu); // zu <= z
            let (wl, wh) = (
                _mm256_blendv_epi8(wv, wu, u_low),
                _mm256_blendv_epi8(wu, wv, u_low),
            );
            let (zl, zh) = (_mm256_min_epi32(zu, z), _mm256_max_epi32(zu, z));
            let (nl, jl) = (
                _mm256_srai_epi32::<8>(wl),
                _mm256_and_si256(wl, _mm256_set1_epi32(0xff)),
            );
            // (z_far - z_near) j <= num d  <=>  !((z_far - z_near) j > num d)
            let near_low = if horizontal {
                _mm256_cmpgt_epi32(_mm256_add_epi32(nl, one), zero) // num >= 0
            } else {
                let rise = _mm256_sub_epi32(zh, zl);
                _mm256_xor_si256(
                    _mm256_cmpgt_epi32(_mm256_mullo_epi32(rise, jl), _mm256_mullo_epi32(nl, d)),
                    _mm256_set1_epi32(-1),
                )
            };
            let near_high = if horizontal {
                zero
            } else {
                let (nh, jh) = (
                    _mm256_srai_epi32::<8>(wh),
                    _mm256_and_si256(wh, _mm256_set1_epi32(0xff)),
                );
                let fall = _mm256_sub_epi32(zl, zh);
                _mm256_xor_si256(
                    _mm256_cmpgt_epi32(_mm256_mullo_epi32(fall, jh), _mm256_mullo_epi32(nh, d)),
                    _mm256_set1_epi32(-1),
                )
            };
            let near = _mm256_and_si256(
                _mm256_cmpgt_epi32(d, steps),
                _mm256_or_si256(near_low, near_high),
            );
            let blocked = _mm256_or_si256(pre, near);
            let keep = !_mm256_movemask_ps(_mm256_castsi256_ps(blocked)) & 0xff;
            push_lanes(cand, v, keep);
            v0 += LANES;
        }
        end
    }

    /// Appends the lanes of `v` set in `keep` (8 bits) to `cand`, whose capacity has room for 8
    /// more.
    #[inline(always)]
    unsafe fn push_lanes(cand: &mut Vec<u32>, v: __m256i, keep: i32) {
        let order = _mm256_loadu_si256(PACK[keep as usize].as_ptr() as *const __m256i);
        let len = cand.len();
        _mm256_storeu_si256(
            cand.as_mut_ptr().add(len) as *mut __m256i,
            _mm256_permutevar8x32_epi32(v, order),
        );
        cand.set_len(len + keep.count_ones() as usize);
    }

    /// Lane state in memory between runs of vector steps: two cursors (current `c*`, other `o*`)
    /// and their directions, the segment's constants, the strips left to test.
    #[derive(Default)]
    #[repr(C, align(32))]
    struct State {
        ci: [i32; LANES],
        cq: [i32; LANES],
        cf: [i32; LANES],
        cp: [i32; LANES],
        cdir: [i32; LANES],
        oi: [i32; LANES],
        oq: [i32; LANES],
        of: [i32; LANES],
        op: [i32; LANES],
        odir: [i32; LANES],
        d: [i32; LANES],
        e: [i32; LANES],
        sx: [i32; LANES],
        rs: [i32; LANES],
        za: [i32; LANES],
        zb: [i32; LANES],
        left: [i32; LANES],
        active: [i32; LANES],
    }

    impl State {
        /// Lane `k` takes pair `s`: forward cursor at step 0, backward at `d - 1`.
        fn fill(&mut self, k: usize, s: &LaneSeg) {
            (self.ci[k], self.cq[k], self.cf[k], self.cp[k], self.cdir[k]) = (0, 0, 0, s.p0, 1);
            (self.oi[k], self.oq[k], self.of[k], self.op[k], self.odir[k]) =
                (s.d - 1, s.qb, s.fb, s.pb, -1);
            (self.d[k], self.e[k], self.sx[k], self.rs[k]) = (s.d, s.e, s.sx, s.rs);
            (self.za[k], self.zb[k]) = (s.za, s.zb);
            self.left[k] = s.d;
            self.active[k] = -1;
        }

        /// Lane `k` idles: a one-step segment at pixel 0 whose tests never run, never done.
        fn idle(&mut self, k: usize) {
            (self.ci[k], self.cq[k], self.cf[k], self.cp[k], self.cdir[k]) = (0, 0, 0, 0, 1);
            (self.oi[k], self.oq[k], self.of[k], self.op[k], self.odir[k]) = (0, 0, 0, 0, 1);
            (self.d[k], self.e[k], self.sx[k], self.rs[k]) = (1, 0, 0, 0);
            (self.za[k], self.zb[k]) = (0, 0);
            self.left[k] = i32::MAX;
            self.active[k] = 0;
        }
    }

    #[inline(always)]
    unsafe fn ld(a: &[i32; LANES]) -> __m256i {
        _mm256_load_si256(a.as_ptr() as *const __m256i)
    }

    #[inline(always)]
    unsafe fn st(a: &mut [i32; LANES], v: __m256i) {
        _mm256_store_si256(a.as_mut_ptr() as *mut __m256i, v)
    }

    /// Walks every pair of `segs` eight at a time, pushing the visible ones' `v` to `out`. Heights are `SCALE` bytes (`BITS` bits) wide at
    /// `base`, read as 32-bit words masked by `MASK`.
    ///
    /// # Safety
    /// The CPU must have AVX2, and the heights and spans must satisfy `Lean::i32_exact`. Every
    /// gathered index is a grid node of its segment's bounding box in its view (the cursors stay
    /// within steps `0..d`), or pixel 0 for idle lanes, and `base` has four bytes of padding
    /// after the last height.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn walk<const SCALE: i32, const MASK: i32, const BITS: i32>(
        base: *const u8,
        segs: &[(u32, LaneSeg)],
        out: &mut Vec<u32>,
    ) {
        let base = base as *const i32;
        let mask = _mm256_set1_epi32(MASK);
        let mut st_ = State::default();
        let mut owner = [u32::MAX; LANES];
        let mut next = 0usize;
        for (k, who) in owner.iter_mut().enumerate() {
            if next < segs.len() {
                st_.fill(k, &segs[next].1);
                *who = segs[next].0;
                next += 1;
            } else {
                st_.idle(k);
            }
        }
        let one = _mm256_set1_epi32(1);
        let zero = _mm256_setzero_si256();
        loop {
            if st_.active.iter().all(|&a| a == 0) {
                return;
            }
            let (mut ci, mut cq, mut cf, mut cp, mut cdir) = (
                ld(&st_.ci),
                ld(&st_.cq),
                ld(&st_.cf),
                ld(&st_.cp),
                ld(&st_.cdir),
            );
            let (mut oi, mut oq, mut of, mut op, mut odir) = (
                ld(&st_.oi),
                ld(&st_.oq),
                ld(&st_.of),
                ld(&st_.op),
                ld(&st_.odir),
            );
            let (d, e, sx, rs) = (ld(&st_.d), ld(&st_.e), ld(&st_.sx), ld(&st_.rs));
            let (za, zb) = (ld(&st_.za), ld(&st_.zb));
            let active = ld(&st_.active);
            let mut left = ld(&st_.left);
            let d1 = _mm256_sub_epi32(d, one);
            let (blocked, done) = loop {
                // Strip ci of the current cursor.
                let f1 = _mm256_add_epi32(cf, e);
                let wrap = _mm256_cmpgt_epi32(f1, d1); // f1 >= d
                let f1 = _mm256_sub_epi32(f1, _mm256_and_si256(wrap, d));
                let q1 = _mm256_sub_epi32(cq, wrap); // +1 where wrapped
                let pc = _mm256_add_epi32(_mm256_add_epi32(cp, sx), _mm256_and_si256(wrap, rs));
                let f1_zero = _mm256_cmpeq_epi32(f1, zero);
                let row = _mm256_andnot_si256(f1_zero, wrap);
                // Row crossing: Z[pr] f1 + Z[pr + sx] (d - f) >= za (e - q1) + zb q1.
                // Z[pr] and Z[pr + sx] are neighbours in memory: one 32-bit load at the lower
                // of the two gives both (where the row is not crossed, a valid load at pr whose
                // values go unused).
                let pr = _mm256_add_epi32(cp, _mm256_and_si256(row, rs));
                let leftward = _mm256_and_si256(row, _mm256_cmpgt_epi32(zero, sx));
                let word = _mm256_i32gather_epi32::<SCALE>(base, _mm256_add_epi32(pr, leftward));
                let first = _mm256_and_si256(word, mask);
                let second = _mm256_and_si256(_mm256_srli_epi32::<BITS>(word), mask);
                let zr0 = _mm256_blendv_epi8(first, second, leftward);
                let zr1 = _mm256_blendv_epi8(second, first, leftward);
                let lhs = _mm256_add_epi32(
                    _mm256_mullo_epi32(zr0, f1),
                    _mm256_mullo_epi32(zr1, _mm256_sub_epi32(d, cf)),
                );
                let rhs = _mm256_add_epi32(
                    _mm256_mullo_epi32(za, _mm256_sub_epi32(e, q1)),
                    _mm256_mullo_epi32(zb, q1),
                );
                // lhs >= rhs  <=>  !(rhs > lhs)
                let block_r = _mm256_andnot_si256(_mm256_cmpgt_epi32(rhs, lhs), row);
                // Column crossing at step i + 1 < d: Z[pc] (d - f1) + Z[pc + rs] f1 >= ...
                let i1 = _mm256_add_epi32(ci, one);
                let col = _mm256_cmpgt_epi32(d, i1);
                let pc1 = _mm256_add_epi32(pc, _mm256_andnot_si256(f1_zero, rs));
                let zc0 = _mm256_and_si256(_mm256_i32gather_epi32::<SCALE>(base, pc), mask);
                let zc1 = _mm256_and_si256(_mm256_i32gather_epi32::<SCALE>(base, pc1), mask);
                let lhs = _mm256_add_epi32(
                    _mm256_mullo_epi32(zc0, _mm256_sub_epi32(d, f1)),
                    _mm256_mullo_epi32(zc1, f1),
                );
                let rhs = _mm256_add_epi32(
                    _mm256_mullo_epi32(za, _mm256_sub_epi32(d, i1)),
                    _mm256_mullo_epi32(zb, i1),
                );
                let block_c = _mm256_andnot_si256(_mm256_cmpgt_epi32(rhs, lhs), col);
                let blocked = _mm256_or_si256(block_r, block_c);
                left = _mm256_sub_epi32(left, one);
                let done = _mm256_and_si256(
                    _mm256_or_si256(blocked, _mm256_cmpeq_epi32(left, zero)),
                    active,
                );
                // Advance the current cursor in its direction.
                let fwd = _mm256_cmpgt_epi32(cdir, zero);
                let fb = _mm256_sub_epi32(cf, e);
                let neg = _mm256_cmpgt_epi32(zero, fb);
                let fb = _mm256_add_epi32(fb, _mm256_and_si256(neg, d));
                let qb = _mm256_add_epi32(cq, neg); // -1 where it wrapped back
                let pb = _mm256_sub_epi32(_mm256_sub_epi32(cp, sx), _mm256_and_si256(neg, rs));
                let ib = _mm256_sub_epi32(ci, one);
                let ni = _mm256_blendv_epi8(ib, i1, fwd);
                let nq = _mm256_blendv_epi8(qb, q1, fwd);
                let nf = _mm256_blendv_epi8(fb, f1, fwd);
                let np = _mm256_blendv_epi8(pb, pc, fwd);
                // The other cursor goes next.
                (ci, cq, cf, cp, cdir, oi, oq, of, op, odir) =
                    (oi, oq, of, op, odir, ni, nq, nf, np, cdir);
                if _mm256_movemask_epi8(done) != 0 {
                    break (blocked, done);
                }
            };
            st(&mut st_.ci, ci);
            st(&mut st_.cq, cq);
            st(&mut st_.cf, cf);
            st(&mut st_.cp, cp);
            st(&mut st_.cdir, cdir);
            st(&mut st_.oi, oi);
            st(&mut st_.oq, oq);
            st(&mut st_.of, of);
            st(&mut st_.op, op);
            st(&mut st_.odir, odir);
            st(&mut st_.left, left);
            let mut b = [0i32; LANES];
            let mut dn = [0i32; LANES];
            _mm256_storeu_si256(b.as_mut_ptr() as *mut __m256i, blocked);
            _mm256_storeu_si256(dn.as_mut_ptr() as *mut __m256i, done);
            for k in 0..LANES {
                if dn[k] == 0 {
                    continue;
                }
                if b[k] == 0 {
                    // Every strip passed: visible.
                    out.push(owner[k]);
                }
                if next < segs.len() {
                    st_.fill(k, &segs[next].1);
                    owner[k] = segs[next].0;
                    next += 1;
                } else {
                    st_.idle(k);
                }
            }
        }
    }
}
