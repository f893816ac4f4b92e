//! Hurst exponent of a 1D series: rescaled range (R/S), detrended fluctuation analysis (DFA-1) and
//! the variogram of a path.
//!
//! # Noise or path
//! R/S and DFA read their input as a *noise* (stationary increments, such as fractional Gaussian
//! noise); the variogram reads a *path* (the running sum of a noise, such as fractional Brownian
//! motion). [`SeriesKind`] says which the data are; [`estimate`] turns a path into its increments for
//! R/S and DFA and a noise into its running sum for the variogram, so all three estimate the same H.
//!
//! # Scales and fits
//! * R/S: window sizes `n` are the powers of two from [`RsOptions::min_window`] (16) to
//!   [`RsOptions::max_window`] (default: a quarter of the series, at most 2^15, the top of the
//!   calibration table). The series is cut into `floor(N/n)` non-overlapping windows from the start;
//!   in each, `R` is the range of the cumulative deviations from the window's mean and `S` the
//!   standard deviation (divisor `n`); `R/S(n)` is the mean over the windows (windows with `S = 0` are
//!   skipped). The raw estimate is the slope of `ln R/S(n)` on `ln n`.
//! * DFA-1: the profile (running sum of deviations from the mean) is cut into non-overlapping
//!   segments of `s` points from the start and again from the end (Kantelhardt et al. 2001, so no data
//!   are left out); a least-squares line is removed in each; `F(s)` is the root mean square of the
//!   residuals over all segments. Scales `s` are `round(2^(k/2))` from [`DfaOptions::min_scale`] (16)
//!   to [`DfaOptions::max_scale`] (default a quarter of the series). H is the slope of `ln F` on
//!   `ln s`. All scales come from one pass over the profile ([`dfa_fluctuations`]): double-double
//!   running sums of `y`, of the running sum of `y` and of `y^2` give each segment's fit in O(1);
//!   they agree with a direct two-pass fit of every segment to about 1e-12 relative (tested to 1e-9).
//! * Variogram: `V(k) = mean_t (B[t+k] - B[t])^2` of the path `B` at lags `k` that are powers of two
//!   from 1 to [`VariogramOptions::max_lag`] (default `N/16`, at most 1024); for fBm `V(k) ~ k^2H`,
//!   so H is half the slope of `ln V` on `ln k`.
//!
//! # Small-sample correction of R/S
//! Three values are reported: the raw slope; the Anis-Lloyd-Peters value `0.5 + slope of
//! ln(R/S(n) / E_AL(n))`, with `E_AL` the expected R/S of white noise of Anis and Lloyd (1976) with
//! Peters' factor `(n - 1/2)/n` (the gamma ratio is computed exactly by recursion at every `n`, not
//! with the `n > 340` approximation); and the calibrated value that [`rescaled_range`] returns as
//! `hurst`. The calibration: `E[R/S](n)` of exact Davies-Harte fGn was tabulated by simulation
//! (`examples/calibrate_rs.rs`, 256 series of 2^17 points for each of 21 values of H from 0.01
//! to 0.99) for `n = 2^3 .. 2^15`; for the window sizes actually used, the slope that each tabulated H
//! would give is computed, and the measured raw slope is mapped back to H by linear interpolation in
//! that monotone relation (linear extrapolation outside it, flagged by `calibrated_in_range`).
//! The table holds `ln E[R/S]`; the estimator takes `ln` of the mean over the few largest windows
//! of one series, slightly lower on average (Jensen), which leaves the small positive bias of the
//! crate docs' table (under 0.01). The Anis-Lloyd-Peters value alone reads about 0.84 at H = 0.9
//! (see the crate docs for the measured errors).

use crate::error::FractalError;
use crate::fit::{ols_slope, LogLogFit};
use crate::rs_table::{RS_TABLE_HURST, RS_TABLE_LN_MEAN, RS_TABLE_LOG2_WINDOW};
use rayon::prelude::*;
use serde::Serialize;

/// How a series is read: as a noise (stationary increments) or as a path (their running sum).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SeriesKind {
    /// Stationary increments (fGn-like); R/S and DFA apply directly. The article's reading of grey
    /// levels, and the default.
    #[default]
    Noise,
    /// A path with stationary increments (fBm-like), such as a topography; R/S and DFA are applied
    /// to its increments, the variogram to the path itself.
    Path,
}

impl SeriesKind {
    /// `"noise"` or `"path"`, as the CLI and the result files write it.
    pub fn name(self) -> &'static str {
        match self {
            SeriesKind::Noise => "noise",
            SeriesKind::Path => "path",
        }
    }
}

impl std::fmt::Display for SeriesKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for SeriesKind {
    type Err = String;

    /// Parses `noise` or `path`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "noise" => Ok(SeriesKind::Noise),
            "path" => Ok(SeriesKind::Path),
            other => Err(format!("{other:?} is not a series kind (noise or path)")),
        }
    }
}

/// Window sizes of the R/S estimator (powers of two, in samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RsOptions {
    /// Smallest window, samples (rounded up to a power of two, at least 8). Default 16.
    pub min_window: usize,
    /// Largest window, samples (rounded down to a power of two); `None`: a quarter of the series,
    /// at most 2^15.
    pub max_window: Option<usize>,
}

impl Default for RsOptions {
    fn default() -> Self {
        RsOptions {
            min_window: 16,
            max_window: None,
        }
    }
}

/// Scales of DFA-1 (segment lengths, samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DfaOptions {
    /// Smallest segment, samples (at least 4). Default 16.
    pub min_scale: usize,
    /// Largest segment, samples; `None`: a quarter of the series.
    pub max_scale: Option<usize>,
}

impl Default for DfaOptions {
    fn default() -> Self {
        DfaOptions {
            min_scale: 16,
            max_scale: None,
        }
    }
}

/// Lags of the variogram (powers of two, samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariogramOptions {
    /// Largest lag, samples; `None`: `N/16`, at most 1024 (at least 2 lags are needed).
    pub max_lag: Option<usize>,
}

#[allow(clippy::derivable_impls)]
impl Default for VariogramOptions {
    fn default() -> Self {
        VariogramOptions { max_lag: None }
    }
}

/// Result of the R/S estimator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RsEstimate {
    /// Calibrated Hurst exponent (dimensionless), the one to use.
    pub hurst: f64,
    /// Raw slope of `ln R/S` on `ln n`.
    pub hurst_raw: f64,
    /// Anis-Lloyd-Peters corrected value.
    pub hurst_anis_lloyd: f64,
    /// Whether the raw slope fell inside the calibration table (otherwise `hurst` is extrapolated).
    pub calibrated_in_range: bool,
    /// The raw log-log fit: `ln n` against `ln R/S(n)`; its `r2` is the fit's R^2.
    pub fit: LogLogFit,
}

/// Result of DFA-1 or the variogram.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HurstEstimate {
    /// Hurst exponent (dimensionless).
    pub hurst: f64,
    /// The log-log fit (`ln` scale against `ln` statistic); `hurst` is its slope (DFA) or half of it
    /// (variogram).
    pub fit: LogLogFit,
}

/// All three estimators on one series.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HurstReport {
    /// How the input was read.
    pub kind: SeriesKind,
    /// Number of values of the input.
    pub len: usize,
    /// R/S on the noise.
    pub rs: RsEstimate,
    /// DFA-1 on the noise.
    pub dfa: HurstEstimate,
    /// Variogram of the path.
    pub variogram: HurstEstimate,
}

impl HurstReport {
    /// Plain-language warnings for estimates outside `(0, 1)` (no fGn/fBm has such an H, so the
    /// surface dimension `3 - H` leaves `(2, 3)`) and for an R/S slope outside the calibration
    /// table (the calibrated H is then a linear extrapolation). Empty when all is in range. The
    /// numbers themselves are reported unchanged.
    pub fn range_warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if !self.rs.calibrated_in_range {
            w.push(format!(
                "R/S raw slope {:.4} lies outside the calibration table; calibrated H {:.4} is extrapolated",
                self.rs.hurst_raw, self.rs.hurst
            ));
        }
        for (name, h) in [
            ("R/S", self.rs.hurst),
            ("DFA", self.dfa.hurst),
            ("variogram", self.variogram.hurst),
        ] {
            if !(h > 0.0 && h < 1.0) {
                w.push(format!(
                    "H by {name} = {h:.4} is outside (0, 1); 3 - H = {:.4} is not a surface dimension in (2, 3)",
                    3.0 - h
                ));
            }
        }
        w
    }
}

/// Options of all three estimators.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HurstOptions {
    /// R/S window sizes.
    pub rs: RsOptions,
    /// DFA scales.
    pub dfa: DfaOptions,
    /// Variogram lags.
    pub variogram: VariogramOptions,
}

/// Checks that a series is finite and not constant.
pub(crate) fn check_series(x: &[f64]) -> Result<(), FractalError> {
    if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(FractalError::NonFinite { index, value });
    }
    if let Some(&first) = x.first() {
        if x.iter().all(|&v| v == first) {
            return Err(FractalError::Constant {
                what: "series",
                value: first,
            });
        }
    }
    Ok(())
}

/// Increments `x[i+1] - x[i]` of a path (one value fewer).
pub fn increments(path: &[f64]) -> Vec<f64> {
    path.windows(2).map(|w| w[1] - w[0]).collect()
}

/// The profile of a noise: running sum of its deviations from the mean (the path whose increments
/// the noise is), as DFA integrates its input first.
pub fn profile(noise: &[f64]) -> Vec<f64> {
    let mean = noise.iter().sum::<f64>() / noise.len().max(1) as f64;
    noise
        .iter()
        .scan(0.0, |acc, v| {
            *acc += v - mean;
            Some(*acc)
        })
        .collect()
}

/// R/S statistic of one window: range of the cumulative deviations from the mean over the standard
/// deviation (divisor `n`); `None` when the window is constant.
pub fn rs_of_window(w: &[f64]) -> Option<f64> {
    let n = w.len() as f64;
    let mean = w.iter().sum::<f64>() / n;
    let (mut acc, mut lo, mut hi, mut ss) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for &v in w {
        let d = v - mean;
        acc += d;
        lo = lo.min(acc);
        hi = hi.max(acc);
        ss += d * d;
    }
    let s = (ss / n).sqrt();
    (s > 0.0).then(|| (hi - lo) / s)
}

/// Window sizes of R/S for a series of `len` values.
fn rs_windows(len: usize, opt: &RsOptions) -> Result<Vec<usize>, FractalError> {
    let lo = opt.min_window.max(8).next_power_of_two();
    let table_max = 1usize << RS_TABLE_LOG2_WINDOW[RS_TABLE_LOG2_WINDOW.len() - 1];
    let hi_req = opt.max_window.unwrap_or((len / 4).min(table_max));
    let hi = if hi_req == 0 {
        0
    } else {
        1usize << (usize::BITS - 1 - hi_req.leading_zeros())
    };
    let hi = hi.min(len);
    let windows: Vec<usize> = (0..usize::BITS)
        .map(|k| 1usize << k)
        .filter(|&n| n >= lo && n <= hi)
        .collect();
    if windows.len() < 3 {
        let min = if opt.max_window.is_some() {
            (lo * 4).max(opt.max_window.unwrap_or(0))
        } else {
            lo * 16
        };
        return Err(FractalError::TooShort {
            method: "R/S (3 window sizes needed)",
            len,
            min,
        });
    }
    Ok(windows)
}

/// Mean R/S over the non-overlapping windows of each size: `(n, mean R/S)` for every window size
/// with at least one non-constant window.
pub fn rs_curve(x: &[f64], windows: &[usize]) -> Vec<(usize, f64)> {
    windows
        .par_iter()
        .filter_map(|&n| {
            let vals: Vec<f64> = x.par_chunks_exact(n).filter_map(rs_of_window).collect();
            (!vals.is_empty()).then(|| (n, vals.iter().sum::<f64>() / vals.len() as f64))
        })
        .collect()
}

/// Expected R/S of `n` independent Gaussian values, Anis and Lloyd (1976) with Peters' factor
/// `(n - 1/2)/n`; the gamma ratio `Gamma((n-1)/2) / Gamma(n/2)` is exact for every `n >= 2`.
pub fn anis_lloyd_expected_rs(n: usize) -> f64 {
    assert!(n >= 2, "expected R/S needs n >= 2");
    // r(n) = Gamma((n-1)/2) / Gamma(n/2); r(2) = sqrt(pi), r(3) = 2 / sqrt(pi),
    // r(n+2) = (n-1)/n r(n).
    let sp = std::f64::consts::PI.sqrt();
    let mut r = if n.is_multiple_of(2) { sp } else { 2.0 / sp };
    let mut k = if n.is_multiple_of(2) { 2 } else { 3 };
    while k < n {
        r *= (k as f64 - 1.0) / k as f64;
        k += 2;
    }
    let sum: f64 = (1..n).map(|i| ((n - i) as f64 / i as f64).sqrt()).sum();
    (n as f64 - 0.5) / n as f64 * r / sp * sum
}

/// Hurst exponent by rescaled range on a noise (see the module docs for the windows and the
/// correction). Errors for series that are too short, constant or not finite.
pub fn rescaled_range(x: &[f64], opt: &RsOptions) -> Result<RsEstimate, FractalError> {
    check_series(x)?;
    let windows = rs_windows(x.len(), opt)?;
    let curve = rs_curve(x, &windows);
    if curve.len() < 3 {
        return Err(FractalError::InvalidOption(format!(
            "R/S: only {} window sizes have a non-constant window",
            curve.len()
        )));
    }
    let lx: Vec<f64> = curve.iter().map(|&(n, _)| (n as f64).ln()).collect();
    let ly: Vec<f64> = curve.iter().map(|&(_, v)| v.ln()).collect();
    let fit = LogLogFit::new(lx.clone(), ly.clone()).expect("3 distinct window sizes");
    let corrected: Vec<f64> = curve
        .iter()
        .map(|&(n, v)| v.ln() - anis_lloyd_expected_rs(n).ln())
        .collect();
    let hurst_anis_lloyd = 0.5 + ols_slope(&lx, &corrected);
    let used: Vec<usize> = curve.iter().map(|&(n, _)| n).collect();
    let (hurst, calibrated_in_range) = calibrate_rs(fit.slope, &used);
    Ok(RsEstimate {
        hurst,
        hurst_raw: fit.slope,
        hurst_anis_lloyd,
        calibrated_in_range,
        fit,
    })
}

/// Tabulated `ln E[R/S](n)` of fGn with Hurst exponent index `j` at window size `n` (interpolated
/// linearly in `log2 n` between table entries, extrapolated from the ends).
fn table_ln_rs(j: usize, n: usize) -> f64 {
    let l = (n as f64).log2();
    let w = &RS_TABLE_LOG2_WINDOW;
    let row = &RS_TABLE_LN_MEAN[j];
    let last = w.len() - 1;
    let i = w
        .iter()
        .position(|&k| k as f64 >= l)
        .unwrap_or(last)
        .clamp(1, last);
    let (x0, x1) = (w[i - 1] as f64, w[i] as f64);
    row[i - 1] + (row[i] - row[i - 1]) * (l - x0) / (x1 - x0)
}

/// Maps a raw R/S slope measured with window sizes `windows` to H through the table; the flag says
/// whether the slope lay inside the table's range.
pub fn calibrate_rs(raw_slope: f64, windows: &[usize]) -> (f64, bool) {
    let lx: Vec<f64> = windows.iter().map(|&n| (n as f64).ln()).collect();
    let slopes: Vec<f64> = (0..RS_TABLE_HURST.len())
        .map(|j| {
            let ly: Vec<f64> = windows.iter().map(|&n| table_ln_rs(j, n)).collect();
            ols_slope(&lx, &ly)
        })
        .collect();
    let last = slopes.len() - 1;
    let in_range = raw_slope >= slopes[0] && raw_slope <= slopes[last];
    // First segment whose upper end reaches the slope (the relation is increasing; the tests check).
    let i = slopes
        .iter()
        .position(|&s| s >= raw_slope)
        .unwrap_or(last)
        .clamp(1, last);
    let (s0, s1) = (slopes[i - 1], slopes[i]);
    let (h0, h1) = (RS_TABLE_HURST[i - 1], RS_TABLE_HURST[i]);
    (h0 + (h1 - h0) * (raw_slope - s0) / (s1 - s0), in_range)
}

/// DFA-1 scales for a series of `len` values.
fn dfa_scales(len: usize, opt: &DfaOptions) -> Result<Vec<usize>, FractalError> {
    let lo = opt.min_scale.max(4);
    let hi = opt.max_scale.unwrap_or(len / 4).min(len);
    let mut scales: Vec<usize> = (0..128)
        .map(|k| 2f64.powf(k as f64 / 2.0).round() as usize)
        .filter(|&s| s >= lo && s <= hi)
        .collect();
    scales.dedup();
    if scales.len() < 3 {
        return Err(FractalError::TooShort {
            method: "DFA (3 scales needed)",
            len,
            min: 4 * 2f64
                .powf(((lo as f64).log2() * 2.0).ceil() / 2.0 + 1.0)
                .round() as usize,
        });
    }
    Ok(scales)
}

/// Block length of the parallel sums (values).
const SUM_BLOCK: usize = 4096;

/// Sum of partial results in their order. Parallel reductions (`par_iter().sum()`) associate
/// differently from run to run, so every parallel floating-point sum here collects its parts in
/// order first and adds them sequentially: results are bit-for-bit reproducible.
fn ordered_sum(parts: Vec<f64>) -> f64 {
    parts.iter().sum()
}

/// A double-double number `hi + lo` (|lo| at most half an ulp of `hi`): about 106 bits, enough that
/// the prefix sums below lose nothing that the segment fits need.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Dd {
    hi: f64,
    lo: f64,
}

/// `a + b` as the rounded sum and its exact rounding error (Knuth's TwoSum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a * b` as the rounded product and its error (Dekker's split; no FMA needed, so it inlines on
/// any x86-64). Exact for finite products far from overflow and underflow.
#[inline(always)]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    const SPLIT: f64 = 134_217_729.0; // 2^27 + 1
    let p = a * b;
    let ca = SPLIT * a;
    let (ah, cb) = (ca - (ca - a), SPLIT * b);
    let bh = cb - (cb - b);
    let (al, bl) = (a - ah, b - bh);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

impl Dd {
    #[inline(always)]
    fn renorm(s: f64, e: f64) -> Dd {
        let hi = s + e;
        Dd {
            hi,
            lo: e - (hi - s),
        }
    }
    /// `self + (b + e)` for a value given as a sum with a small error term `e`.
    #[inline(always)]
    fn add2(self, b: f64, e: f64) -> Dd {
        let (s, err) = two_sum(self.hi, b);
        Dd::renorm(s, err + (self.lo + e))
    }
    #[inline(always)]
    fn add(self, o: Dd) -> Dd {
        self.add2(o.hi, o.lo)
    }
    #[inline(always)]
    fn sub(self, o: Dd) -> Dd {
        self.add2(-o.hi, -o.lo)
    }
    #[inline(always)]
    fn mul_f64(self, b: f64) -> Dd {
        let (p, e) = two_prod(self.hi, b);
        Dd::renorm(p, e + self.lo * b)
    }
}

/// Compensated running sums of the profile `y` over `k < i`: `p0 = sum y_k`,
/// `r = sum (i - 1 - k) y_k` (the running sum of `p0`, which gives the time-weighted sums of any
/// segment without multiplying by large indices) and `p2 = sum y_k^2`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Prefix {
    p0: Dd,
    r: Dd,
    p2: Dd,
}

impl Prefix {
    /// The sums over `k <= i` from those over `k < i` and `y_i`.
    #[inline(always)]
    fn push(self, y: f64) -> Prefix {
        let (sq, sq_err) = two_prod(y, y);
        Prefix {
            p0: self.p0.add2(y, 0.0),
            r: self.r.add(self.p0),
            p2: self.p2.add2(sq, sq_err),
        }
    }
}

/// Residual sum of squares of the least-squares line through the `s` profile values of the
/// segment `[a, a + s)`, from the running sums at `a` and at `a + s`: O(1) per segment.
#[inline]
fn segment_rss(at_a: &Prefix, at_b: &Prefix, s: usize) -> f64 {
    if s <= 2 {
        return 0.0; // a line through one or two points
    }
    let sf = s as f64;
    let s0 = at_b.p0.sub(at_a.p0);
    // Sum of squared deviations from the mean, centred on m close to the mean: the big terms cancel
    // in double-double, the remaining s (mean - m)^2 is below 1e-30 relative.
    let m = s0.hi / sf;
    let (mm, mm_err) = two_prod(m, m);
    let syy = at_b
        .p2
        .sub(at_a.p2)
        .sub(s0.mul_f64(2.0 * m))
        .add(Dd { hi: mm, lo: mm_err }.mul_f64(sf));
    // w = sum over the segment of (a + s - 1 - k) y_k; with local time t = k - a and its mean
    // tm = (s - 1)/2: sum (t - tm)(y - mean) = tm * s0 - w.
    let w = at_b.r.sub(at_a.r).sub(at_a.p0.mul_f64(sf));
    let sty = s0.mul_f64((sf - 1.0) / 2.0).sub(w).hi;
    let stt = sf * (sf * sf - 1.0) / 12.0;
    (syy.hi + syy.lo - sty * sty / stt).max(0.0)
}

/// Segments of one scale from one origin: boundaries `origin, origin + s, ..`, the last at or
/// before `end`; residuals summed in segment order (the same bits for any number of threads).
struct Progression {
    s: usize,
    next: usize,
    end: usize,
    first: bool,
    last: Prefix,
    sum: f64,
}

impl Progression {
    fn new(s: usize, origin: usize, n: usize) -> Progression {
        Progression {
            s,
            next: origin,
            end: origin + (n - origin) / s * s,
            first: true,
            last: Prefix::default(),
            sum: 0.0,
        }
    }
    /// Takes the boundaries in `[c0, c0 + buf.len())`, `buf[j]` being the running sums at `c0 + j`.
    fn take(&mut self, c0: usize, buf: &[Prefix]) {
        let c1 = (c0 + buf.len() - 1).min(self.end);
        while self.next <= c1 {
            let p = buf[self.next - c0];
            if !self.first {
                self.sum += segment_rss(&self.last, &p, self.s);
            }
            self.first = false;
            self.last = p;
            self.next += self.s;
        }
    }
}

/// Indices per pass over the running sums (48 bytes each: the buffer stays in L2).
const PREFIX_CHUNK: usize = 4096;

/// Fluctuation functions `F(s)` of DFA-1 on the profile `y` at every scale (forward and backward
/// segments), in one pass over `y`: running double-double sums, each segment's detrended residual
/// in O(1) from them (O(N + N sum 1/s) in all). Scales must lie in `1..=y.len()`.
pub fn dfa_fluctuations(y: &[f64], scales: &[usize]) -> Vec<f64> {
    let n = y.len();
    assert!(
        scales.iter().all(|&s| s >= 1 && s <= n),
        "DFA scales must lie in 1..=len"
    );
    // Forward segments from 0 and backward ones from n % s (the same when s divides n).
    let mut progs: Vec<Progression> = scales
        .iter()
        .flat_map(|&s| {
            let back = (!n.is_multiple_of(s)).then(|| Progression::new(s, n % s, n));
            std::iter::once(Progression::new(s, 0, n)).chain(back)
        })
        .collect();
    let mut buf = Vec::with_capacity(PREFIX_CHUNK + 1);
    buf.push(Prefix::default());
    let mut c0 = 0;
    loop {
        progs.iter_mut().for_each(|p| p.take(c0, &buf));
        if c0 + buf.len() > n {
            break;
        }
        let last = *buf.last().expect("never empty");
        c0 += buf.len() - 1;
        buf.clear();
        buf.push(last);
        let c1 = (c0 + PREFIX_CHUNK).min(n);
        let mut acc = last;
        for &v in &y[c0..c1] {
            acc = acc.push(v);
            buf.push(acc);
        }
    }
    let mut out = Vec::with_capacity(scales.len());
    let mut it = progs.iter().peekable();
    while let Some(fwd) = it.next() {
        let s = fwd.s;
        let back = if !n.is_multiple_of(s) {
            it.next().expect("backward progression").sum
        } else {
            fwd.sum
        };
        // The mean over all 2k segments of their mean squared residual (RSS / s).
        out.push(((fwd.sum + back) / (2 * (n / s)) as f64 / s as f64).sqrt());
    }
    out
}

/// Fluctuation function `F(s)` of DFA-1 on the profile `y` (forward and backward segments).
pub fn dfa_fluctuation(y: &[f64], s: usize) -> f64 {
    dfa_fluctuations(y, &[s])[0]
}

/// Hurst exponent by DFA-1 on a noise (see the module docs). Errors for series that are too short,
/// constant or not finite.
pub fn dfa(x: &[f64], opt: &DfaOptions) -> Result<HurstEstimate, FractalError> {
    check_series(x)?;
    dfa_of_profile(&profile(x), opt)
}

/// [`dfa`] given the noise's [`profile`] (so that a caller holding it needs no second copy of a
/// long series); the profile is one value per noise sample.
pub fn dfa_of_profile(y: &[f64], opt: &DfaOptions) -> Result<HurstEstimate, FractalError> {
    let scales = dfa_scales(y.len(), opt)?;
    let f: Vec<(usize, f64)> = scales
        .iter()
        .copied()
        .zip(dfa_fluctuations(y, &scales))
        .filter(|&(_, f)| f > 0.0)
        .collect();
    if f.len() < 3 {
        return Err(FractalError::InvalidOption(format!(
            "DFA: only {} scales have a non-zero fluctuation (the series is a straight line at those scales)",
            f.len()
        )));
    }
    let fit = LogLogFit::new(
        f.iter().map(|&(s, _)| (s as f64).ln()).collect(),
        f.iter().map(|&(_, v)| v.ln()).collect(),
    )
    .expect("3 distinct scales");
    Ok(HurstEstimate {
        hurst: fit.slope,
        fit,
    })
}

/// Variogram `V(k) = mean (B[t+k] - B[t])^2` of a path at lag `k` (samples).
pub fn variogram_at(path: &[f64], k: usize) -> f64 {
    let m = path.len() - k;
    // Fixed blocks summed in order: the same bits whatever the number of threads.
    let blocks: Vec<f64> = (0..m.div_ceil(SUM_BLOCK))
        .into_par_iter()
        .map(|b| {
            (b * SUM_BLOCK..((b + 1) * SUM_BLOCK).min(m))
                .map(|t| (path[t + k] - path[t]).powi(2))
                .sum::<f64>()
        })
        .collect();
    ordered_sum(blocks) / m as f64
}

/// Hurst exponent of a path from its variogram: half the slope of `ln V(k)` on `ln k` (see the
/// module docs). Errors for paths that are too short, constant or not finite.
pub fn variogram(path: &[f64], opt: &VariogramOptions) -> Result<HurstEstimate, FractalError> {
    check_series(path)?;
    let hi = opt
        .max_lag
        .unwrap_or((path.len() / 16).min(1024))
        .min(path.len().saturating_sub(1));
    let lags: Vec<usize> = (0..usize::BITS)
        .map(|k| 1usize << k)
        .filter(|&k| k <= hi)
        .collect();
    if lags.len() < 2 {
        return Err(FractalError::TooShort {
            method: "the variogram (lags 1 and 2 needed)",
            len: path.len(),
            min: if opt.max_lag.is_some() { 3 } else { 32 },
        });
    }
    let v: Vec<(usize, f64)> = lags
        .iter()
        .map(|&k| (k, variogram_at(path, k)))
        .filter(|&(_, v)| v > 0.0)
        .collect();
    if v.len() < 2 {
        return Err(FractalError::InvalidOption(
            "variogram: the path does not change at 2 of the lags".into(),
        ));
    }
    let fit = LogLogFit::new(
        v.iter().map(|&(k, _)| (k as f64).ln()).collect(),
        v.iter().map(|&(_, v)| v.ln()).collect(),
    )
    .expect("2 distinct lags");
    Ok(HurstEstimate {
        hurst: fit.slope / 2.0,
        fit,
    })
}

/// All three estimators on one series read as `kind` (see the module docs): R/S and DFA on the
/// noise (the increments of a path), the variogram on the path (the running sum of a noise).
pub fn estimate(
    x: &[f64],
    kind: SeriesKind,
    opt: &HurstOptions,
) -> Result<HurstReport, FractalError> {
    check_series(x)?;
    // No copies of the series beyond the one it needs (a 8192^2 micrograph's rows are 0.5 GB of
    // f64): a noise is used as it is and its profile serves both DFA and the variogram; a path
    // is used as it is, with its increments and their profile for R/S and DFA.
    let ((rs, dfa), variogram) = match kind {
        SeriesKind::Noise => {
            let path = profile(x);
            rayon::join(
                || {
                    rayon::join(
                        || rescaled_range(x, &opt.rs),
                        || dfa_of_profile(&path, &opt.dfa),
                    )
                },
                || variogram(&path, &opt.variogram),
            )
        }
        SeriesKind::Path => {
            let noise = increments(x);
            rayon::join(
                || rayon::join(|| rescaled_range(&noise, &opt.rs), || dfa(&noise, &opt.dfa)),
                || variogram(x, &opt.variogram),
            )
        }
    };
    Ok(HurstReport {
        kind,
        len: x.len(),
        rs: rs?,
        dfa: dfa?,
        variogram: variogram?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use semvis_image::synth::fractional_gaussian_noise;

    /// The former two-pass fit of one segment (mean first, then centred sums): the reference for
    /// the O(1) prefix-sum fit.
    fn detrended_ms_two_pass(y: &[f64]) -> f64 {
        let s = y.len() as f64;
        let tm = (s - 1.0) / 2.0;
        let ym = y.iter().sum::<f64>() / s;
        let (mut stt, mut sty, mut syy) = (0.0, 0.0, 0.0);
        for (t, &v) in y.iter().enumerate() {
            let dt = t as f64 - tm;
            let dy = v - ym;
            stt += dt * dt;
            sty += dt * dy;
            syy += dy * dy;
        }
        if stt == 0.0 {
            return 0.0;
        }
        ((syy - sty * sty / stt) / s).max(0.0)
    }

    /// The former `dfa_fluctuation`: every forward and backward segment fitted in two passes.
    fn dfa_fluctuation_two_pass(y: &[f64], s: usize) -> f64 {
        let n = y.len();
        let fwd: f64 = y.chunks_exact(s).map(detrended_ms_two_pass).sum();
        let back: f64 = if n.is_multiple_of(s) {
            fwd
        } else {
            y[n % s..].chunks_exact(s).map(detrended_ms_two_pass).sum()
        };
        ((fwd + back) / (2 * (n / s)) as f64).sqrt()
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
    }

    #[test]
    fn double_double_pieces_are_exact() {
        // 0.1 * 0.1 and (1 + 2^-30)^2 have known rounding errors: the pair sums back exactly.
        let a = 1.0 + 2f64.powi(-30);
        let (p, e) = two_prod(a, a);
        assert_eq!(p, 1.0 + 2f64.powi(-29));
        assert_eq!(e, 2f64.powi(-60));
        let (s, e) = two_sum(1.0, 2f64.powi(-60));
        assert_eq!((s, e), (1.0, 2f64.powi(-60)));
        let d = Dd { hi: 1e16, lo: 0.0 }
            .add2(1.0, 0.0)
            .sub(Dd { hi: 1e16, lo: 0.0 });
        assert_eq!(d.hi + d.lo, 1.0);
    }

    #[test]
    fn prefix_fit_agrees_with_the_two_pass_fit() {
        // Profiles of noises with H from anti-persistent to strongly persistent, far from zero
        // (an offset of 1e6 stresses cancellation) and at every scale type: divisors of n and not,
        // s = 3 (smallest with a residual), s = n, s close to n.
        for (n, h, seed, offset, scale) in [
            (1000usize, 0.3, 1u64, 0.0, 1.0),
            (4099, 0.5, 2, 1e6, 1.0),
            (20_000, 0.9, 3, -3e4, 250.0),
            (65_536, 0.7, 4, 0.0, 1e-3),
        ] {
            let x = fractional_gaussian_noise(n, h, seed);
            let mut y = profile(&x);
            y.iter_mut().for_each(|v| *v = *v * scale + offset);
            let mut scales = vec![
                3,
                4,
                5,
                7,
                16,
                23,
                100,
                181,
                256,
                n / 3,
                n / 2 + 1,
                n - 1,
                n,
            ];
            scales.retain(|&s| s >= 3 && s <= n);
            let got = dfa_fluctuations(&y, &scales);
            for (&s, &f) in scales.iter().zip(&got) {
                let want = dfa_fluctuation_two_pass(&y, s);
                assert!(
                    rel(f, want) < 1e-9,
                    "n = {n}, s = {s}: prefix {f}, two-pass {want}"
                );
                assert_eq!(f, dfa_fluctuation(&y, s), "one scale alone, s = {s}");
            }
        }
    }

    #[test]
    fn prefix_fit_edge_cases() {
        // A straight line has no residual at any scale; a line plus one kink only in the segments
        // holding the kink.
        let line: Vec<f64> = (0..50).map(|t| 3.0 - 0.25 * t as f64).collect();
        for f in dfa_fluctuations(&line, &[1, 2, 3, 4, 7, 25, 50]) {
            assert!(f < 1e-12, "{f}");
        }
        // Constant runs and ties.
        let steps: Vec<f64> = (0..64).map(|t| (t / 8) as f64).collect();
        for s in [2usize, 3, 4, 8, 9, 16, 63, 64] {
            let f = dfa_fluctuations(&steps, &[s])[0];
            let want = dfa_fluctuation_two_pass(&steps, s);
            assert!(
                (f - want).abs() < 1e-12 * want.max(1.0),
                "s = {s}: {f} vs {want}"
            );
        }
        // n = 2 and n = 3 by hand: the line through 0, 1, 0 is flat at 1/3, residuals -1/3, 2/3,
        // -1/3 (RSS 2/3), so F(3) = sqrt(RSS / 3) = sqrt(2/9); two points are always on a line.
        assert_eq!(dfa_fluctuations(&[5.0, -1.0], &[1, 2]), vec![0.0, 0.0]);
        let f = dfa_fluctuations(&[0.0, 1.0, 0.0], &[3])[0];
        assert!((f - (2.0f64 / 9.0).sqrt()).abs() < 1e-15, "{f}");
        // Forward and backward segments differ when s does not divide n: 0,0,0,0,9 at s = 2 has
        // forward segments [0,0],[0,0] and backward [0,0],[0,9], both lines: F = 0; at s = 3,
        // forward [0,0,0] (0), backward [0,0,9] (RSS 13.5): F = sqrt(13.5 / (2 * 3)).
        let y = [0.0, 0.0, 0.0, 0.0, 9.0];
        let f = dfa_fluctuations(&y, &[2, 3]);
        assert_eq!(f[0], 0.0);
        assert!((f[1] - (13.5f64 / 6.0).sqrt()).abs() < 1e-12, "{}", f[1]);
        assert!((f[1] - dfa_fluctuation_two_pass(&y, 3)).abs() < 1e-12);
    }

    #[test]
    fn dfa_estimate_unchanged_to_1e9() {
        let x = fractional_gaussian_noise(100_000, 0.6, 9);
        let est = dfa(&x, &DfaOptions::default()).unwrap();
        let y = profile(&x);
        let scales = dfa_scales(x.len(), &DfaOptions::default()).unwrap();
        let ly: Vec<f64> = scales
            .iter()
            .map(|&s| dfa_fluctuation_two_pass(&y, s).ln())
            .collect();
        let lx: Vec<f64> = scales.iter().map(|&s| (s as f64).ln()).collect();
        assert!((est.hurst - ols_slope(&lx, &ly)).abs() < 1e-9);
    }

    #[test]
    fn calibration_reproduces_its_table() {
        // The slope that the table itself gives for H_j maps back to H_j, for several window sets.
        for (lo, hi) in [(3u32, 15u32), (4, 14), (4, 8), (5, 12)] {
            let windows: Vec<usize> = (lo..=hi).map(|k| 1usize << k).collect();
            let lx: Vec<f64> = windows.iter().map(|&n| (n as f64).ln()).collect();
            for (j, &h) in RS_TABLE_HURST.iter().enumerate() {
                let ly: Vec<f64> = windows.iter().map(|&n| table_ln_rs(j, n)).collect();
                let (got, inside) = calibrate_rs(ols_slope(&lx, &ly), &windows);
                assert!(
                    (got - h).abs() < 1e-9 && inside,
                    "2^{lo}..2^{hi}, H = {h}: {got}"
                );
            }
        }
        // Interpolation in log2 n between table columns: halfway between 2^4 and 2^5.
        let mid = table_ln_rs(10, 23);
        let l = 23f64.log2();
        let expect = RS_TABLE_LN_MEAN[10][1]
            + (RS_TABLE_LN_MEAN[10][2] - RS_TABLE_LN_MEAN[10][1]) * (l - 4.0);
        assert!((mid - expect).abs() < 1e-12);
    }

    #[test]
    fn table_rises_with_window_and_with_hurst() {
        for row in RS_TABLE_LN_MEAN.iter() {
            assert!(row.windows(2).all(|w| w[1] > w[0]));
        }
        for j in 1..RS_TABLE_HURST.len() {
            let last = RS_TABLE_LOG2_WINDOW.len() - 1;
            assert!(RS_TABLE_LN_MEAN[j][last] > RS_TABLE_LN_MEAN[j - 1][last]);
        }
    }
}
