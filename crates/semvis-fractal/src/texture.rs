//! Areal surface texture as ISO 25178-2 defines it, and the power spectral density.
//!
//! A height field `z[y][x]` sampled every `dx` along x (columns) and `dy` along y (rows) is first
//! levelled ([`Levelling`]: the least-squares mean plane or polynomial is the reference surface, so
//! heights are measured from it; `none` keeps the form and measures from the mean height). Then:
//!
//! * height parameters, over the `n` levelled heights: `Sa = mean |z|`, `Sq = sqrt(mean z^2)`,
//!   `Ssk = mean z^3 / Sq^3`, `Sku = mean z^4 / Sq^4`, `Sp = max z`, `Sv = -min z` (the depth of
//!   the deepest pit, a positive number as in ISO 25178-2:2012), `Sz = Sp + Sv`;
//! * hybrid parameters, from the slopes `gx = dz/dx`, `gy = dz/dy` by central differences (one-sided
//!   at the border, as `numpy.gradient`), on the lateral scale: `Sdq = sqrt(mean(gx^2 + gy^2))`,
//!   `Sdr = 100 mean(sqrt(1 + gx^2 + gy^2) - 1)` (percent of developed area);
//! * spatial parameters, from the autocorrelation `f(tx, ty) = sum z(x, y) z(x + tx, y + ty) /
//!   sum z^2` of the levelled field padded with zeros (a linear, not circular, correlation; by FFT).
//!   Along 360 rays through the origin (half a degree apart; `f` is point-symmetric) the first
//!   distance at which `f` falls to `s` = [`ACF_THRESHOLD`] (0.2, the standard's default) is found
//!   by bilinear interpolation of `f` and linear interpolation between samples a quarter pixel
//!   apart. `Sal` is the shortest such distance (fastest decay), `Str = Sal / longest` (1 for an
//!   isotropic surface, towards 0 for a strongly directional one; where `f` does not fall to `s`
//!   along a ray within the field, that ray's length counts as its distance, so `Str` is an upper
//!   bound there), `Std` the direction of the largest angular power (see [`texture`]).
//!
//! The PSD ([`Psd`]): `P(fx, fy) = |Z(fx, fy)|^2 dx dy / (nx ny)` with `Z` the discrete Fourier
//! transform of the levelled heights, at frequencies `k / (nx dx)`, `l / (ny dy)`; in height^2 x
//! length^2 (e.g. grey level^2 µm^2), frequencies in 1/length. Parseval's theorem makes its sum
//! times `dfx dfy` equal `Sq^2` exactly. The radial PSD averages `P` over rings of width
//! `max(dfx, dfy)`; its rings' sums times their sample counts give the same `Sq^2`. For a
//! self-affine surface of Hurst exponent `H`, `P(f) ~ f^-(2H + 2)` (so the fractal dimension
//! `3 - H` gives the slope `-(8 - 2 D)`).
//!
//! Heights are in the field's unit: grey levels for a micrograph read as heights, so `Sa`, `Sq`,
//! `Sp`, `Sv`, `Sz` are grey levels and `Sdq` grey levels per lateral unit. Lateral lengths (`Sal`,
//! the PSD's frequencies) are in micrometres when the pixel size is known, else in pixels.

use crate::error::FractalError;
use ndarray::Array2;
use rayon::prelude::*;
use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;

/// The autocorrelation level whose first crossing defines `Sal` and `Str` (ISO 25178-2's default).
pub const ACF_THRESHOLD: f64 = 0.2;

/// Rays of the autocorrelation searched for `Sal` and `Str` (over 180 degrees).
const ACF_RAYS: usize = 360;

/// Bins of the angular power spectrum for `Std` (over 180 degrees).
const ANGULAR_BINS: usize = 360;

/// The form removed before the parameters: the reference surface heights are measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Levelling {
    /// No form removed: heights are measured from their mean.
    None,
    /// The least-squares plane `a + b x + c y`.
    #[default]
    Plane,
    /// The least-squares polynomial of this total degree in x and y (1 = the plane).
    Poly(u8),
}

/// Highest polynomial degree [`Levelling::Poly`] accepts.
pub const MAX_POLY_DEGREE: u8 = 6;

impl std::str::FromStr for Levelling {
    type Err = FractalError;
    fn from_str(s: &str) -> Result<Self, FractalError> {
        match s {
            "none" => Ok(Levelling::None),
            "plane" => Ok(Levelling::Plane),
            _ => {
                let k = s
                    .strip_prefix("poly:")
                    .and_then(|k| k.parse::<u8>().ok())
                    .filter(|k| (1..=MAX_POLY_DEGREE).contains(k))
                    .ok_or_else(|| {
                        FractalError::InvalidOption(format!(
                            "levelling {s:?}: expected none, plane or poly:K with K in 1..={MAX_POLY_DEGREE}"
                        ))
                    })?;
                Ok(if k == 1 {
                    Levelling::Plane
                } else {
                    Levelling::Poly(k)
                })
            }
        }
    }
}

impl std::fmt::Display for Levelling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Levelling::None => f.write_str("none"),
            Levelling::Plane => f.write_str("plane"),
            Levelling::Poly(k) => write!(f, "poly:{k}"),
        }
    }
}

impl Levelling {
    /// The polynomial's total degree (0 for none: only the mean).
    pub fn degree(self) -> usize {
        match self {
            Levelling::None => 0,
            Levelling::Plane => 1,
            Levelling::Poly(k) => k as usize,
        }
    }
}

/// Subtracts the least-squares polynomial of total degree `degree` in x and y from `z` (degree 0:
/// the mean). Coordinates are scaled to [-1, 1] for a well-conditioned fit; the fitted surface
/// does not depend on that scaling.
pub fn level(z: &Array2<f64>, levelling: Levelling) -> Array2<f64> {
    let (rows, cols) = z.dim();
    let degree = levelling.degree();
    let terms: Vec<(usize, usize)> = (0..=degree)
        .flat_map(|d| (0..=d).map(move |j| (d - j, j)))
        .collect();
    let scaled = |i: usize, n: usize| {
        if n > 1 {
            2.0 * i as f64 / (n - 1) as f64 - 1.0
        } else {
            0.0
        }
    };
    let xs: Vec<f64> = (0..cols).map(|c| scaled(c, cols)).collect();
    let ys: Vec<f64> = (0..rows).map(|r| scaled(r, rows)).collect();
    let basis = |x: f64, y: f64, out: &mut [f64]| {
        for (o, &(px, py)) in out.iter_mut().zip(&terms) {
            *o = x.powi(px as i32) * y.powi(py as i32);
        }
    };
    let t = terms.len();
    // Normal equations, accumulated row by row in parallel.
    let (ata, atz) = (0..rows)
        .into_par_iter()
        .map(|r| {
            let mut ata = vec![0.0; t * t];
            let mut atz = vec![0.0; t];
            let mut b = vec![0.0; t];
            for c in 0..cols {
                basis(xs[c], ys[r], &mut b);
                let v = z[[r, c]];
                for i in 0..t {
                    atz[i] += b[i] * v;
                    for j in 0..=i {
                        ata[i * t + j] += b[i] * b[j];
                    }
                }
            }
            (ata, atz)
        })
        .reduce(
            || (vec![0.0; t * t], vec![0.0; t]),
            |(mut a, mut z), (b, y)| {
                a.iter_mut().zip(&b).for_each(|(p, q)| *p += q);
                z.iter_mut().zip(&y).for_each(|(p, q)| *p += q);
                (a, z)
            },
        );
    let mut a = ata;
    for i in 0..t {
        for j in i + 1..t {
            a[i * t + j] = a[j * t + i];
        }
    }
    let coef = solve(a, atz, t);
    let mut out: Vec<f64> = z.iter().copied().collect();
    out.par_chunks_mut(cols).enumerate().for_each(|(r, row)| {
        let mut b = vec![0.0; t];
        for (c, v) in row.iter_mut().enumerate() {
            basis(xs[c], ys[r], &mut b);
            *v -= b.iter().zip(&coef).map(|(p, q)| p * q).sum::<f64>();
        }
    });
    Array2::from_shape_vec((rows, cols), out).expect("the field's size")
}

/// Solves the `t x t` system `a x = b` by Gaussian elimination with partial pivoting; a singular
/// direction (too few rows or columns for the degree) gets coefficient 0.
fn solve(mut a: Vec<f64>, mut b: Vec<f64>, t: usize) -> Vec<f64> {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let mut pivots = vec![usize::MAX; t];
    let mut row = 0;
    for col in 0..t {
        let Some(p) =
            (row..t).max_by(|&i, &j| a[i * t + col].abs().total_cmp(&a[j * t + col].abs()))
        else {
            break;
        };
        if a[p * t + col].abs() <= 1e-12 * scale {
            continue;
        }
        for k in 0..t {
            a.swap(row * t + k, p * t + k);
        }
        b.swap(row, p);
        for i in 0..t {
            if i != row {
                let f = a[i * t + col] / a[row * t + col];
                if f != 0.0 {
                    for k in 0..t {
                        a[i * t + k] -= f * a[row * t + k];
                    }
                    b[i] -= f * b[row];
                }
            }
        }
        pivots[col] = row;
        row += 1;
    }
    (0..t)
        .map(|col| match pivots[col] {
            usize::MAX => 0.0,
            r => b[r] / a[r * t + col],
        })
        .collect()
}

/// What [`texture`] measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextureOptions {
    /// The form removed first.
    pub levelling: Levelling,
    /// Lateral sampling step along x (columns), in the lateral unit.
    pub dx: f64,
    /// Lateral sampling step along y (rows), in the lateral unit.
    pub dy: f64,
}

impl Default for TextureOptions {
    fn default() -> Self {
        TextureOptions {
            levelling: Levelling::Plane,
            dx: 1.0,
            dy: 1.0,
        }
    }
}

/// The ISO 25178-2 parameters of a height field (see the module documentation for the
/// definitions and units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Texture {
    /// Arithmetic mean height, height unit.
    pub sa: f64,
    /// Root mean square height, height unit.
    pub sq: f64,
    /// Skewness (dimensionless).
    pub ssk: f64,
    /// Kurtosis (dimensionless; 3 for Gaussian heights).
    pub sku: f64,
    /// Maximum peak height, height unit.
    pub sp: f64,
    /// Maximum pit depth (positive), height unit.
    pub sv: f64,
    /// Maximum height `Sp + Sv`, height unit.
    pub sz: f64,
    /// Root mean square gradient, height unit per lateral unit.
    pub sdq: f64,
    /// Developed interfacial area ratio, percent.
    pub sdr: f64,
    /// Autocorrelation length (fastest decay to 0.2), lateral unit.
    pub sal: f64,
    /// Texture aspect ratio (0..1).
    pub str: f64,
    /// Texture direction, degrees in [0, 180): the direction of the surface's lay, counter-clockwise
    /// from the x axis (columns) with y pointing up the image's rows (see [`texture`]).
    pub std: f64,
    /// The form removed.
    pub levelling: Levelling,
}

/// The power spectral density of a levelled height field.
#[derive(Debug, Clone, PartialEq)]
pub struct Psd {
    /// The 2D PSD `P[l][k]` at frequencies `fy = l' dfy`, `fx = k' dfx` with `k' = k` for
    /// `k < nx / 2 + 1`, else `k - nx` (the FFT's order), height^2 x length^2.
    pub psd_2d: Array2<f64>,
    /// Frequency step along x, 1 / lateral unit.
    pub dfx: f64,
    /// Frequency step along y, 1 / lateral unit.
    pub dfy: f64,
    /// The radial PSD.
    pub radial: RadialPsd,
}

/// The PSD averaged over rings of the frequency plane.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RadialPsd {
    /// Mean radial frequency of each ring's samples, 1 / lateral unit (rings without samples
    /// are left out).
    pub frequency: Vec<f64>,
    /// Mean PSD of each ring, height^2 x length^2.
    pub psd: Vec<f64>,
    /// Frequency samples in each ring.
    pub samples: Vec<usize>,
}

fn planner_fft(n: usize, inverse: bool) -> std::sync::Arc<dyn rustfft::Fft<f64>> {
    thread_local! {
        static PLANNER: std::cell::RefCell<FftPlanner<f64>> = std::cell::RefCell::new(FftPlanner::new());
    }
    PLANNER.with(|p| {
        let mut p = p.borrow_mut();
        if inverse {
            p.plan_fft_inverse(n)
        } else {
            p.plan_fft_forward(n)
        }
    })
}

/// 2D FFT in place of a row-major `rows x cols` grid (any sizes; rows in parallel, then columns
/// through a transposed copy). Unscaled in both directions.
fn fft_2d(data: &mut [Complex<f64>], rows: usize, cols: usize, inverse: bool) {
    data.par_chunks_mut(cols).for_each(|row| {
        planner_fft(cols, inverse).process(row);
    });
    let mut t = vec![Complex::new(0.0, 0.0); rows * cols];
    t.par_chunks_mut(rows).enumerate().for_each(|(c, col)| {
        for (r, v) in col.iter_mut().enumerate() {
            *v = data[r * cols + c];
        }
        planner_fft(rows, inverse).process(col);
    });
    data.par_chunks_mut(cols).enumerate().for_each(|(r, row)| {
        for (c, v) in row.iter_mut().enumerate() {
            *v = t[c * rows + r];
        }
    });
}

/// A size at least `n` whose only prime factors are 2, 3 and 5 (fast for the FFT).
fn smooth_size(n: usize) -> usize {
    (n..)
        .find(|&m| {
            let mut k = m;
            for p in [2, 3, 5] {
                while k % p == 0 {
                    k /= p;
                }
            }
            k == 1
        })
        .expect("a 5-smooth number exists above any n")
}

/// Signed FFT index `k` of `n` samples: `k` below `n / 2 + 1`, else `k - n`.
fn signed(k: usize, n: usize) -> f64 {
    if k <= n / 2 {
        k as f64
    } else {
        k as f64 - n as f64
    }
}

fn check(z: &Array2<f32>) -> Result<Array2<f64>, FractalError> {
    let (rows, cols) = z.dim();
    if rows < 3 || cols < 3 {
        return Err(FractalError::TooSmall {
            rows,
            cols,
            method: "surface texture",
            need: "at least 3 x 3 pixels".into(),
        });
    }
    if let Some((index, v)) = z.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(FractalError::NonFinite {
            index,
            value: *v as f64,
        });
    }
    Ok(z.mapv(f64::from))
}

fn check_steps(dx: f64, dy: f64) -> Result<(), FractalError> {
    if !(dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0) {
        return Err(FractalError::InvalidOption(format!(
            "sampling steps dx = {dx}, dy = {dy}: both must be positive lengths"
        )));
    }
    Ok(())
}

/// The levelled heights of `z`, checked (finite, at least 3 x 3, not flat after levelling).
pub fn levelled(z: &Array2<f32>, levelling: Levelling) -> Result<Array2<f64>, FractalError> {
    let z = level(&check(z)?, levelling);
    let peak = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak == 0.0 {
        return Err(FractalError::Constant {
            what: "levelled height field",
            value: 0.0,
        });
    }
    Ok(z)
}

/// The ISO 25178-2 parameters of `z` (see the module documentation).
///
/// `Std`: the power spectrum `|Z|^2` (without the zero frequency) is summed over 360 angular bins
/// of half a degree by the direction of each frequency, `atan2(-fy, fx)` (y up, so angles are
/// counter-clockwise on the image); the bin of the largest sum is the direction across the lay,
/// and `Std` the lay's direction, 90 degrees from it, in [0, 180). Ridges running along the rows
/// (parallel to x) give 0, along the columns 90.
pub fn texture(z: &Array2<f32>, options: &TextureOptions) -> Result<Texture, FractalError> {
    check_steps(options.dx, options.dy)?;
    let z = levelled(z, options.levelling)?;
    let (rows, cols) = z.dim();
    let n = (rows * cols) as f64;
    let (mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0);
    let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
    for &v in z.iter() {
        let v2 = v * v;
        s1 += v.abs();
        s2 += v2;
        s3 += v2 * v;
        s4 += v2 * v2;
        hi = hi.max(v);
        lo = lo.min(v);
    }
    let sq = (s2 / n).sqrt();
    let (sdq, sdr) = slopes(&z, options.dx, options.dy);
    let (sal, str) = autocorrelation_lengths(&z, options.dx, options.dy);
    let std = texture_direction(&z, options.dx, options.dy);
    Ok(Texture {
        sa: s1 / n,
        sq,
        ssk: s3 / n / sq.powi(3),
        sku: s4 / n / sq.powi(4),
        sp: hi,
        sv: -lo,
        sz: hi - lo,
        sdq,
        sdr,
        sal,
        str,
        std,
        levelling: options.levelling,
    })
}

/// `(Sdq, Sdr %)` from central-difference slopes (one-sided at the border).
fn slopes(z: &Array2<f64>, dx: f64, dy: f64) -> (f64, f64) {
    let (rows, cols) = z.dim();
    let d = |a: f64, b: f64, steps: usize, h: f64| (b - a) / (steps as f64 * h);
    let (sq_sum, area_sum) = (0..rows)
        .into_par_iter()
        .map(|r| {
            let (r0, r1) = (r.saturating_sub(1), (r + 1).min(rows - 1));
            let mut acc = (0.0, 0.0);
            for c in 0..cols {
                let (c0, c1) = (c.saturating_sub(1), (c + 1).min(cols - 1));
                let gx = d(z[[r, c0]], z[[r, c1]], c1 - c0, dx);
                let gy = d(z[[r0, c]], z[[r1, c]], r1 - r0, dy);
                let g2 = gx * gx + gy * gy;
                acc.0 += g2;
                acc.1 += (1.0 + g2).sqrt() - 1.0;
            }
            acc
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    let n = (rows * cols) as f64;
    ((sq_sum / n).sqrt(), 100.0 * area_sum / n)
}

/// The normalised linear autocorrelation of `z` (zero-padded FFT), centred: element
/// `[rows - 1 + ty][cols - 1 + tx]` holds `f(tx, ty)`, so the array is `(2 rows - 1) x (2 cols -
/// 1)` with `f = 1` at its centre.
pub fn autocorrelation(z: &Array2<f64>) -> Array2<f64> {
    let (rows, cols) = z.dim();
    let (pr, pc) = (smooth_size(2 * rows - 1), smooth_size(2 * cols - 1));
    let mut data = vec![Complex::new(0.0, 0.0); pr * pc];
    for ((r, c), &v) in z.indexed_iter() {
        data[r * pc + c].re = v;
    }
    fft_2d(&mut data, pr, pc, false);
    data.par_iter_mut()
        .for_each(|v| *v = Complex::new(v.norm_sqr(), 0.0));
    fft_2d(&mut data, pr, pc, true);
    let zero = data[0].re;
    Array2::from_shape_fn((2 * rows - 1, 2 * cols - 1), |(i, j)| {
        let ty = (i + pr - (rows - 1)) % pr;
        let tx = (j + pc - (cols - 1)) % pc;
        data[ty * pc + tx].re / zero
    })
}

/// `(Sal, Str)` of `z` from its autocorrelation along [`ACF_RAYS`] rays.
fn autocorrelation_lengths(z: &Array2<f64>, dx: f64, dy: f64) -> (f64, f64) {
    let acf = autocorrelation(z);
    let (rows, cols) = z.dim();
    let (cy, cx) = ((rows - 1) as f64, (cols - 1) as f64);
    let at = |x: f64, y: f64| -> f64 {
        // Bilinear interpolation; the caller keeps (x, y) inside the array.
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (i, j) = (y0 as usize, x0 as usize);
        let (i1, j1) = ((i + 1).min(2 * rows - 2), (j + 1).min(2 * cols - 2));
        let v00 = acf[[i, j]];
        let v01 = acf[[i, j1]];
        let v10 = acf[[i1, j]];
        let v11 = acf[[i1, j1]];
        (v00 * (1.0 - fx) + v01 * fx) * (1.0 - fy) + (v10 * (1.0 - fx) + v11 * fx) * fy
    };
    let step = 0.25 * dx.min(dy);
    let distances: Vec<f64> = (0..ACF_RAYS)
        .into_par_iter()
        .map(|k| {
            let theta = std::f64::consts::PI * k as f64 / ACF_RAYS as f64;
            let (ux, uy) = (theta.cos(), theta.sin());
            let mut prev = (0.0, 1.0);
            let mut r = step;
            loop {
                let (x, y) = (cx + r * ux / dx, cy + r * uy / dy);
                if x < 0.0 || y < 0.0 || x > 2.0 * cx || y > 2.0 * cy {
                    // No decay to the threshold along this ray within the field.
                    return prev.0;
                }
                let v = at(x, y);
                if v <= ACF_THRESHOLD {
                    let (r0, v0) = prev;
                    return r0 + (v0 - ACF_THRESHOLD) / (v0 - v) * (r - r0);
                }
                prev = (r, v);
                r += step;
            }
        })
        .collect();
    let shortest = distances.iter().copied().fold(f64::INFINITY, f64::min);
    let longest = distances.iter().copied().fold(0.0, f64::max);
    (shortest, shortest / longest)
}

/// `Std`, degrees in [0, 180) (see [`texture`]).
fn texture_direction(z: &Array2<f64>, dx: f64, dy: f64) -> f64 {
    let (rows, cols) = z.dim();
    let spectrum = power_spectrum(z);
    let (dfx, dfy) = (1.0 / (cols as f64 * dx), 1.0 / (rows as f64 * dy));
    let mut bins = vec![0.0; ANGULAR_BINS];
    for ((l, k), &p) in spectrum.indexed_iter() {
        let (fx, fy) = (signed(k, cols) * dfx, signed(l, rows) * dfy);
        if fx == 0.0 && fy == 0.0 {
            continue;
        }
        let angle = (-fy).atan2(fx).rem_euclid(std::f64::consts::PI);
        let b =
            ((angle / std::f64::consts::PI * ANGULAR_BINS as f64).round() as usize) % ANGULAR_BINS;
        bins[b] += p;
    }
    let (peak, _) = bins
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |best, (i, &v)| {
            if v > best.1 {
                (i, v)
            } else {
                best
            }
        });
    let across = 180.0 * peak as f64 / ANGULAR_BINS as f64;
    (across + 90.0).rem_euclid(180.0)
}

/// `|Z|^2` of the DFT of `z` (unscaled), in the FFT's order.
fn power_spectrum(z: &Array2<f64>) -> Array2<f64> {
    let (rows, cols) = z.dim();
    let mut data: Vec<Complex<f64>> = z.iter().map(|&v| Complex::new(v, 0.0)).collect();
    fft_2d(&mut data, rows, cols, false);
    Array2::from_shape_vec(
        (rows, cols),
        data.into_iter().map(|c| c.norm_sqr()).collect(),
    )
    .expect("the grid's size")
}

/// The power spectral density of `z` after `levelling`, with lateral steps `dx`, `dy` (see the
/// module documentation for the normalisation and units).
pub fn psd(z: &Array2<f32>, levelling: Levelling, dx: f64, dy: f64) -> Result<Psd, FractalError> {
    check_steps(dx, dy)?;
    let z = levelled(z, levelling)?;
    let (rows, cols) = z.dim();
    let scale = dx * dy / (rows * cols) as f64;
    let psd_2d = power_spectrum(&z).mapv(|p| p * scale);
    let (dfx, dfy) = (1.0 / (cols as f64 * dx), 1.0 / (rows as f64 * dy));
    let ring = dfx.max(dfy);
    let rings = ((signed(cols / 2, cols) * dfx).hypot(signed(rows / 2, rows) * dfy) / ring).round()
        as usize
        + 1;
    let mut sum_f = vec![0.0; rings];
    let mut sum_p = vec![0.0; rings];
    let mut count = vec![0usize; rings];
    for ((l, k), &p) in psd_2d.indexed_iter() {
        let f = (signed(k, cols) * dfx).hypot(signed(l, rows) * dfy);
        let b = ((f / ring).round() as usize).min(rings - 1);
        sum_f[b] += f;
        sum_p[b] += p;
        count[b] += 1;
    }
    let mut radial = RadialPsd {
        frequency: Vec::new(),
        psd: Vec::new(),
        samples: Vec::new(),
    };
    for b in 0..rings {
        if count[b] > 0 {
            radial.frequency.push(sum_f[b] / count[b] as f64);
            radial.psd.push(sum_p[b] / count[b] as f64);
            radial.samples.push(count[b]);
        }
    }
    Ok(Psd {
        psd_2d,
        dfx,
        dfy,
        radial,
    })
}

impl RadialPsd {
    /// The slope of `log P` against `log f` over the rings with `lo <= f <= hi` (least squares;
    /// `None` with fewer than two such rings).
    pub fn slope(&self, lo: f64, hi: f64) -> Option<crate::LogLogFit> {
        let (x, y): (Vec<f64>, Vec<f64>) = self
            .frequency
            .iter()
            .zip(&self.psd)
            .filter(|(&f, &p)| f >= lo && f <= hi && f > 0.0 && p > 0.0)
            .map(|(&f, &p)| (f.ln(), p.ln()))
            .unzip();
        crate::LogLogFit::new(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn field(rows: usize, cols: usize, f: impl Fn(f64, f64) -> f64) -> Array2<f32> {
        Array2::from_shape_fn((rows, cols), |(r, c)| f(c as f64, r as f64) as f32)
    }

    #[test]
    fn a_hand_worked_three_by_three_field() {
        // Heights 0..8 row by row minus their mean 4 (no form removed): -4 .. 4.
        let z = field(3, 3, |x, y| 3.0 * y + x);
        let t = texture(
            &z,
            &TextureOptions {
                levelling: Levelling::None,
                ..Default::default()
            },
        )
        .unwrap();
        // |z| = 4,3,2,1,0,1,2,3,4: Sa = 20 / 9; z^2 sums to 60: Sq = sqrt(60 / 9).
        assert!((t.sa - 20.0 / 9.0).abs() < 1e-12);
        assert!((t.sq - (60.0f64 / 9.0).sqrt()).abs() < 1e-12);
        assert!(t.ssk.abs() < 1e-12, "symmetric heights");
        // z^4 sums to 2 (256 + 81 + 16 + 1) = 708: Sku = (708 / 9) / (60 / 9)^2.
        assert!((t.sku - (708.0 / 9.0) / (60.0f64 / 9.0).powi(2)).abs() < 1e-12);
        assert_eq!((t.sp, t.sv, t.sz), (4.0, 4.0, 8.0));
        // The slopes are 1 along x and 3 along y everywhere (one-sided differences of a plane
        // are exact): Sdq = sqrt(10), Sdr = 100 (sqrt(11) - 1).
        assert!((t.sdq - 10f64.sqrt()).abs() < 1e-12);
        assert!((t.sdr - 100.0 * (11f64.sqrt() - 1.0)).abs() < 1e-9);
        // The plane is the form: levelled, nothing is left to measure.
        assert!(matches!(
            texture(&z, &TextureOptions::default()),
            Err(FractalError::Constant { .. })
        ));
    }

    #[test]
    fn a_sinusoid_has_the_analytic_parameters() {
        // z = A sin(2 pi x / L), 16 whole periods of 32 px along x, 256 rows.
        let (a, l) = (2.0, 32.0);
        let z = field(256, 512, |x, _| a * (2.0 * PI * x / l).sin());
        let t = texture(
            &z,
            &TextureOptions {
                levelling: Levelling::None,
                dx: 0.5,
                dy: 0.5,
            },
        )
        .unwrap();
        // Sa = 2 A / pi for the continuous sinusoid; sampled N = 32 times a period, the mean of
        // |sin| is (2 / N) cot(pi / N) exactly (0.3 % below 2 / pi). The sampled means of sin^2
        // and sin^4 are 1/2 and 3/8 exactly: Sq = A / sqrt 2, Sku = 1.5.
        let n = 32.0;
        assert!(
            (t.sa - a * 2.0 / n / (PI / n).tan()).abs() < 1e-5,
            "Sa {}",
            t.sa
        );
        assert!((t.sa - 2.0 * a / PI).abs() < 0.004 * a);
        assert!((t.sq - a / 2f64.sqrt()).abs() < 1e-5, "Sq {}", t.sq);
        assert!(t.ssk.abs() < 1e-5, "Ssk {}", t.ssk);
        assert!((t.sku - 1.5).abs() < 1e-5, "Sku {}", t.sku);
        // The autocorrelation of a sinusoid is cos(2 pi tx / L) along x and 1 along y: it falls to
        // 0.2 at tx = L acos(0.2) / (2 pi), in length units (L = 32 px of 0.5).
        let sal = 16.0 * 0.2f64.acos() / (2.0 * PI);
        assert!((t.sal - sal).abs() < 0.01 * sal, "Sal {} vs {sal}", t.sal);
        assert!(t.str < 0.05, "Str {}", t.str);
        // Ridges along the columns (z varies with x only): the lay runs at 90 degrees.
        assert_eq!(t.std, 90.0);
        // Slopes: A 2 pi / L cos(...), rms A 2 pi / (L sqrt 2) in height per length.
        let sdq = a * 2.0 * PI / (16.0 * 2f64.sqrt());
        assert!((t.sdq - sdq).abs() < 0.01 * sdq, "Sdq {} vs {sdq}", t.sdq);
    }

    #[test]
    fn a_tilted_plane_levelled_has_no_height() {
        let z = field(40, 50, |x, y| 3.0 + 0.25 * x - 0.5 * y);
        let flat = level(&check(&z).unwrap(), Levelling::Plane);
        assert!(
            flat.iter().all(|v| v.abs() < 1e-5),
            "a plane is its own form"
        );
        // A quadratic form is removed by poly:2, not by the plane.
        let bowl = field(40, 50, |x, y| 0.01 * (x - 20.0).powi(2) + 0.02 * x * y);
        let z = check(&bowl).unwrap();
        assert!(level(&z, Levelling::Poly(2)).iter().all(|v| v.abs() < 1e-4));
        assert!(level(&z, Levelling::Plane).iter().any(|v| v.abs() > 1.0));
        assert_eq!("poly:2".parse::<Levelling>().unwrap(), Levelling::Poly(2));
        assert_eq!("poly:1".parse::<Levelling>().unwrap(), Levelling::Plane);
        assert!("poly:9".parse::<Levelling>().is_err());
        assert!("tilt".parse::<Levelling>().is_err());
        // Levelling makes the parameters blind to an added plane.
        let rough = field(64, 64, |x, y| ((x * 0.7).sin() * (y * 0.3).cos()) * 5.0);
        let tilted = field(64, 64, |x, y| {
            ((x * 0.7).sin() * (y * 0.3).cos()) * 5.0 + 0.3 * x - 0.2 * y
        });
        let (a, b) = (
            texture(&rough, &TextureOptions::default()).unwrap(),
            texture(&tilted, &TextureOptions::default()).unwrap(),
        );
        for (p, q) in [(a.sa, b.sa), (a.sq, b.sq), (a.sku, b.sku), (a.sal, b.sal)] {
            assert!((p - q).abs() < 1e-4 * p.abs().max(1.0), "{p} vs {q}");
        }
    }

    #[test]
    fn parseval_the_psd_integrates_to_sq_squared() {
        let z = field(48, 60, |x, y| {
            (x * 0.37).sin() * 3.0 + (y * 1.1 + x * 0.2).cos()
        });
        let (dx, dy) = (0.02, 0.03);
        let t = texture(
            &z,
            &TextureOptions {
                dx,
                dy,
                ..Default::default()
            },
        )
        .unwrap();
        let p = psd(&z, Levelling::Plane, dx, dy).unwrap();
        let total: f64 = p.psd_2d.sum() * p.dfx * p.dfy;
        assert!(
            (total - t.sq * t.sq).abs() < 1e-9 * total,
            "{total} vs {}",
            t.sq * t.sq
        );
        let rings: f64 = p
            .radial
            .psd
            .iter()
            .zip(&p.radial.samples)
            .map(|(p, &n)| p * n as f64)
            .sum::<f64>()
            * p.dfx
            * p.dfy;
        assert!((rings - total).abs() < 1e-9 * total);
        assert_eq!(p.radial.samples.iter().sum::<usize>(), 48 * 60);
    }

    #[test]
    fn the_autocorrelation_by_fft_is_the_direct_sum() {
        let z = check(&field(5, 7, |x, y| (x * 1.3 + y * y * 0.7).sin())).unwrap();
        let acf = autocorrelation(&z);
        let zero: f64 = z.iter().map(|v| v * v).sum();
        for ty in -4i64..=4 {
            for tx in -6i64..=6 {
                let mut s = 0.0;
                for y in 0..5i64 {
                    for x in 0..7i64 {
                        let (u, v) = (x + tx, y + ty);
                        if (0..7).contains(&u) && (0..5).contains(&v) {
                            s += z[[y as usize, x as usize]] * z[[v as usize, u as usize]];
                        }
                    }
                }
                let got = acf[[(ty + 4) as usize, (tx + 6) as usize]];
                assert!(
                    (got - s / zero).abs() < 1e-12,
                    "({tx}, {ty}): {got} vs {}",
                    s / zero
                );
            }
        }
    }

    #[test]
    fn refuses_what_it_cannot_measure() {
        assert!(matches!(
            texture(&Array2::zeros((2, 9)), &TextureOptions::default()),
            Err(FractalError::TooSmall { .. })
        ));
        let mut z = field(8, 8, |x, y| x * y);
        z[[3, 3]] = f32::NAN;
        assert!(matches!(
            texture(&z, &TextureOptions::default()),
            Err(FractalError::NonFinite { index: 27, .. })
        ));
        assert!(matches!(
            texture(
                &field(8, 8, |x, _| x.sin()),
                &TextureOptions {
                    dx: 0.0,
                    ..Default::default()
                }
            ),
            Err(FractalError::InvalidOption(_))
        ));
    }
}
