//! Areal surface texture as ISO 25178-2 defines it, and the power spectral density.
//!
//! A height field `z[y][x]` sampled every `dx` along x (columns) and `dy` along y (rows) is first
//! levelled ([`Levelling`]: the least-squares mean plane or polynomial is the reference surface, so
//! heights are measured from it; `none` keeps the form and measures from the mean height). Then:
//!
//! * height parameters, over the `n` levelled heights: `Sa = mean |z|`, `Sq = sqrt(mean z^2)`,
//!   `Ssk = mean z^3 / Sq^3`, `Sku = mean z^4 / Sq^4`, `Sp = max z`, `Sv = -min z` (the depth of
//!   the deepest pit, a positive number as in ISO 25178-2:2012), `Sz = Sp + Sv`;
//! * hybrid parameters, on the lateral scale: `Sdq = sqrt(mean gx^2 + mean gy^2)` from forward
//!   differences (`gx` over the horizontal neighbour pairs, `gy` over the vertical ones), and `Sdr
//!   = 100 (A / A0 - 1)` (percent), `A` the area of the surface over the grid's cells, each cell
//!   the mean of its two triangulations (ISO 25178-2:2021, D.15), `A0` their projected area;
//! * spatial parameters, from the autocorrelation `f(tx, ty)` of the levelled field: the linear
//!   (zero-padded, not circular) correlation by FFT, each lag divided by its number of overlapping
//!   pairs, over the zero lag. Along 360 rays through the origin (half a degree apart; `f` is
//!   point-symmetric) the first distance at which `f` falls to `s` = [`ACF_THRESHOLD`] (0.2, the
//!   standard's default) is found by bilinear interpolation of `f` and linear interpolation
//!   between samples a quarter pixel apart. `Sal` is the shortest such distance (fastest decay),
//!   `Str = Sal / longest` (1 for an isotropic surface, towards 0 for a strongly directional one);
//!   `Std` the direction of the dominant wave vector ([`texture()`]).
//!
//! These are surfalize's conventions (0.19), except two: where `f` does not fall to `s` along a
//! ray within the field (a lay longer than the field), that ray's length counts as its decay
//! distance, so `Str` is a bound (surfalize reports NaN; its `on_undefined='bound'` is the same
//! bound). `Std` bins the amplitude `|Z|`, as surfalize does.
//! surfalize applies no form removal unless asked (its `level()` is `plane` here).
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
use serde::{Deserialize, Serialize};

/// The autocorrelation level whose first crossing defines `Sal` and `Str` (ISO 25178-2's default).
pub const ACF_THRESHOLD: f64 = 0.2;

/// Rays of the autocorrelation searched for `Sal` and `Str` (over 180 degrees).
const ACF_RAYS: usize = 360;

/// Bins of the angular amplitude spectrum for `Std` (over 180 degrees).
const ANGULAR_BINS: usize = 360;

/// Rows per block of the parallel sums: fixed blocks summed in order keep every result
/// bit-identical whatever the threads.
const ROW_BLOCK: usize = 32;

/// `f` of each block of [`ROW_BLOCK`] rows of `0..rows`, in parallel, in block order.
fn row_blocks<T: Send>(rows: usize, f: impl Fn(std::ops::Range<usize>) -> T + Sync) -> Vec<T> {
    (0..rows.div_ceil(ROW_BLOCK))
        .into_par_iter()
        .map(|b| f(b * ROW_BLOCK..((b + 1) * ROW_BLOCK).min(rows)))
        .collect()
}

/// Adds `b` to `a` element by element.
fn add_into<T: Copy + std::ops::AddAssign>(a: &mut [T], b: &[T]) {
    a.iter_mut().zip(b).for_each(|(x, &y)| *x += y);
}

/// The form removed before the parameters: the reference surface heights are measured from
/// (serialised as its name: `none`, `plane`, `poly:K`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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

impl Serialize for Levelling {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Levelling {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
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
/// does not depend on that scaling. The monomials `x^a y^b` are separable, so the normal
/// equations come from each row's moments `sum_x x^a z` and the fit is evaluated row by row.
pub fn level<T: Copy + Into<f64> + Sync>(z: &Array2<T>, levelling: Levelling) -> Array2<f64> {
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
    // powers[a][i] = coordinate_i^a.
    let powers = |n: usize| -> Vec<Vec<f64>> {
        (0..=degree)
            .map(|a| (0..n).map(|i| scaled(i, n).powi(a as i32)).collect())
            .collect()
    };
    let (px, py) = (powers(cols), powers(rows));
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    let t = terms.len();
    // sum over the grid of x^(a + a') y^(b + b') = (sum_x x^(a + a')) (sum_y y^(b + b')).
    let (sx, sy): (Vec<f64>, Vec<f64>) = (0..=2 * degree)
        .map(|e| {
            let (a, b) = (e.min(degree), e - e.min(degree));
            (
                px[a].iter().zip(&px[b]).map(|(p, q)| p * q).sum::<f64>(),
                py[a].iter().zip(&py[b]).map(|(p, q)| p * q).sum::<f64>(),
            )
        })
        .unzip();
    let mut ata = vec![0.0; t * t];
    for (i, &(a, b)) in terms.iter().enumerate() {
        for (j, &(c, d)) in terms.iter().enumerate() {
            ata[i * t + j] = sx[a + c] * sy[b + d];
        }
    }
    // Row moments m[r][a] = sum_x x^a z[r][x], then sum_y y^b m[r][a].
    let moments: Vec<Vec<f64>> = row_blocks(rows, |range| {
        range
            .map(|r| {
                let row = z.row(r);
                (0..=degree)
                    .map(|a| row.iter().zip(&px[a]).map(|(&v, p)| v.into() * p).sum())
                    .collect::<Vec<f64>>()
            })
            .collect::<Vec<_>>()
    })
    .into_iter()
    .flatten()
    .collect();
    let atz: Vec<f64> = terms
        .iter()
        .map(|&(a, b)| {
            sum(&(0..rows)
                .map(|r| py[b][r] * moments[r][a])
                .collect::<Vec<_>>())
        })
        .collect();
    let coef = solve(ata, atz, t);
    let mut out = vec![0.0; rows * cols];
    out.par_chunks_mut(cols).enumerate().for_each(|(r, row)| {
        // The fit along this row: sum_a x^a q_a with q_a = sum_b coef_ab y^b.
        let mut q = vec![0.0; degree + 1];
        for (&(a, b), &c) in terms.iter().zip(&coef) {
            q[a] += c * py[b][r];
        }
        for ((x, v), &h) in row.iter_mut().enumerate().zip(z.row(r)) {
            *v = h.into() - (0..=degree).map(|a| q[a] * px[a][x]).sum::<f64>();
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// Texture direction, degrees in [0, 180): the dominant wave vector's direction (the lay runs
    /// perpendicular to it), counter-clockwise from the x axis with y up the image (see
    /// [`texture`]).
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
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RadialPsd {
    /// Mean radial frequency of each ring's samples, 1 / lateral unit (rings without samples
    /// are left out).
    pub frequency: Vec<f64>,
    /// Mean PSD of each ring, height^2 x length^2.
    pub psd: Vec<f64>,
    /// Frequency samples in each ring.
    pub samples: Vec<usize>,
}

/// Columns of the padded spectrum moved together in a transpose: reads stay in cache lines.
const TRANSPOSE_BLOCK: usize = 16;

fn complex_fft(n: usize, inverse: bool) -> std::sync::Arc<dyn rustfft::Fft<f64>> {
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

fn real_planner<T>(f: impl FnOnce(&mut realfft::RealFftPlanner<f64>) -> T) -> T {
    thread_local! {
        static PLANNER: std::cell::RefCell<realfft::RealFftPlanner<f64>> =
            std::cell::RefCell::new(realfft::RealFftPlanner::new());
    }
    PLANNER.with(|p| f(&mut p.borrow_mut()))
}

/// The DFT of a `rows x cols` field padded with zeros to `2 rows x 2 cols`, over the half plane
/// of x frequencies `0..=cols` (the rest follows by conjugate symmetry), stored by x frequency:
/// `data[k * 2 rows + l]` is the transform at y index `l`, x index `k`. Its even-indexed samples
/// are the DFT of the field itself, its power the transform of the linear autocorrelation.
struct PaddedSpectrum {
    rows: usize,
    cols: usize,
    data: Vec<Complex<f64>>,
}

impl PaddedSpectrum {
    fn of(z: &Array2<f64>) -> Self {
        let (rows, cols) = z.dim();
        let (pr, pc, half) = (2 * rows, 2 * cols, cols + 1);
        let zero = Complex::new(0.0, 0.0);
        // Real transforms of the field's rows (the padding rows transform to zero).
        let r2c = real_planner(|p| p.plan_fft_forward(pc));
        let mut by_row = vec![zero; rows * half];
        let z = z.as_standard_layout();
        let flat = z.as_slice().expect("standard layout");
        by_row
            .par_chunks_mut(half)
            .zip(flat.par_chunks(cols))
            .for_each_init(
                || vec![0.0; pc],
                |input, (out, row)| {
                    // The plan may scramble its input: the padding is zeroed each time.
                    input[..cols].copy_from_slice(row);
                    input[cols..].fill(0.0);
                    r2c.process(input, out).expect("buffer sizes of the plan");
                },
            );
        // Blocked transpose into columns of 2 rows samples, then the columns' transforms.
        let mut data = vec![zero; half * pr];
        data.par_chunks_mut(pr * TRANSPOSE_BLOCK)
            .enumerate()
            .for_each(|(block, chunk)| {
                let k0 = block * TRANSPOSE_BLOCK;
                let width = chunk.len() / pr;
                for l in 0..rows {
                    let src = &by_row[l * half + k0..l * half + k0 + width];
                    for (j, &v) in src.iter().enumerate() {
                        chunk[j * pr + l] = v;
                    }
                }
                let fft = complex_fft(pr, false);
                for column in chunk.chunks_mut(pr) {
                    fft.process(column);
                }
            });
        PaddedSpectrum { rows, cols, data }
    }

    /// `|Z|^2` of the DFT of the unpadded field, `[l][k]` in the FFT's order, unscaled.
    fn power(&self) -> Array2<f64> {
        let (rows, cols, pr) = (self.rows, self.cols, 2 * self.rows);
        let mut out = vec![0.0; rows * cols];
        out.par_chunks_mut(cols).enumerate().for_each(|(l, row)| {
            for (k, v) in row.iter_mut().enumerate() {
                // Unpadded (l, k) is padded (2l, 2k); beyond the stored half plane, its
                // conjugate mirror (-2l, -2k) has the same power.
                let (kk, ll) = if 2 * k <= cols {
                    (2 * k, 2 * l)
                } else {
                    (2 * cols - 2 * k, (pr - 2 * l) % pr)
                };
                *v = self.data[kk * pr + ll].norm_sqr();
            }
        });
        Array2::from_shape_vec((rows, cols), out).expect("the field's size")
    }

    /// Folds `f(acc, fx, fy, w, |Z|^2)` over the unpadded field's frequencies `(fx, fy)` (1 /
    /// length, steps `dx`, `dy`) of the half plane `k = 0..=cols / 2`, each sample standing for
    /// itself and its conjugate mirror (`w = 2`; `w = 1` where the mirror is in the half plane
    /// too: `k = 0` and the Nyquist column). Power and the angle mod 180 degrees and the radius
    /// are the same at a frequency and its mirror, so a fold of those over the half plane is the
    /// fold over the whole plane. Blocks of columns in parallel, added in order.
    fn fold_half_plane<T: Send>(
        &self,
        (dx, dy): (f64, f64),
        init: impl Fn() -> T + Sync,
        f: impl Fn(&mut T, f64, f64, f64, f64) + Sync,
        add: impl Fn(&mut T, T),
    ) -> T {
        let (rows, cols, pr) = (self.rows, self.cols, 2 * self.rows);
        let (dfx, dfy) = (1.0 / (cols as f64 * dx), 1.0 / (rows as f64 * dy));
        let ks = cols / 2 + 1;
        let blocks: Vec<T> = (0..ks.div_ceil(ROW_BLOCK))
            .into_par_iter()
            .map(|b| {
                let mut acc = init();
                for k in b * ROW_BLOCK..((b + 1) * ROW_BLOCK).min(ks) {
                    let w = if k == 0 || 2 * k == cols { 1.0 } else { 2.0 };
                    let fx = k as f64 * dfx;
                    let column = &self.data[2 * k * pr..2 * k * pr + pr];
                    for l in 0..rows {
                        let fy = signed(l, rows) * dfy;
                        f(&mut acc, fx, fy, w, column[2 * l].norm_sqr());
                    }
                }
                acc
            })
            .collect();
        let mut total = init();
        for b in blocks {
            add(&mut total, b);
        }
        total
    }

    /// The linear autocorrelation ([`autocorrelation`]'s definition), consuming the spectrum.
    fn autocorrelation(mut self) -> Autocorrelation {
        let (rows, cols) = (self.rows, self.cols);
        let (pr, pc, half) = (2 * rows, 2 * cols, cols + 1);
        self.data
            .par_chunks_mut(pr * TRANSPOSE_BLOCK)
            .for_each(|chunk| {
                let fft = complex_fft(pr, true);
                for column in chunk.chunks_mut(pr) {
                    column
                        .iter_mut()
                        .for_each(|v| *v = Complex::new(v.norm_sqr(), 0.0));
                    fft.process(column);
                }
            });
        // Back to rows of the half plane (a blocked transpose), then real inverse transforms.
        let c2r = real_planner(|p| p.plan_fft_inverse(pc));
        // Kept in single precision: each lag is rounded on its own (relative 6e-8), after the
        // transforms in double precision.
        let mut raw = vec![0.0f32; pr * pc];
        let data = &self.data;
        raw.par_chunks_mut(pc * TRANSPOSE_BLOCK)
            .enumerate()
            .for_each_init(
                || {
                    (
                        vec![Complex::new(0.0, 0.0); TRANSPOSE_BLOCK * half],
                        vec![0.0f64; pc],
                    )
                },
                |(rows_of, line), (block, out)| {
                    let l0 = block * TRANSPOSE_BLOCK;
                    let height = out.len() / pc;
                    for k in 0..half {
                        let src = &data[k * pr + l0..k * pr + l0 + height];
                        for (j, &v) in src.iter().enumerate() {
                            rows_of[j * half + k] = v;
                        }
                    }
                    for (row, dest) in rows_of.chunks_mut(half).zip(out.chunks_mut(pc)) {
                        // The power's transform is real; rounding leaves imaginary dust where
                        // the real inverse needs exact zeros.
                        row[0].im = 0.0;
                        row[half - 1].im = 0.0;
                        c2r.process(row, line).expect("buffer sizes of the plan");
                        dest.iter_mut()
                            .zip(line.iter())
                            .for_each(|(d, &v)| *d = v as f32);
                    }
                },
            );
        let zero = f64::from(raw[0]) / (rows * cols) as f64;
        Autocorrelation {
            rows,
            cols,
            raw,
            zero,
        }
    }
}

/// The linear autocorrelation of a `rows x cols` field as the inverse FFT left it: lag `(tx, ty)`
/// at `raw[(ty mod 2 rows) * 2 cols + (tx mod 2 cols)]`, unnormalised.
struct Autocorrelation {
    rows: usize,
    cols: usize,
    raw: Vec<f32>,
    /// The zero lag's mean product (its sum over `rows cols` pairs).
    zero: f64,
}

impl Autocorrelation {
    /// `f(tx, ty)` for `|tx| < cols`, `|ty| < rows`: the lag's mean product over its pairs, over
    /// the zero lag's.
    fn at(&self, tx: i64, ty: i64) -> f64 {
        let (pr, pc) = (2 * self.rows as i64, 2 * self.cols as i64);
        let pairs =
            (self.rows - ty.unsigned_abs() as usize) * (self.cols - tx.unsigned_abs() as usize);
        let i = ty.rem_euclid(pr) as usize * pc as usize + tx.rem_euclid(pc) as usize;
        f64::from(self.raw[i]) / pairs as f64 / self.zero
    }

    /// The centred array ([`autocorrelation`]).
    fn centred(&self) -> Array2<f64> {
        let (rows, cols) = (self.rows as i64, self.cols as i64);
        Array2::from_shape_fn((2 * self.rows - 1, 2 * self.cols - 1), |(i, j)| {
            self.at(j as i64 - (cols - 1), i as i64 - (rows - 1))
        })
    }
}

/// Signed FFT index `k` of `n` samples: `k` below `n / 2 + 1`, else `k - n`.
fn signed(k: usize, n: usize) -> f64 {
    if k <= n / 2 {
        k as f64
    } else {
        k as f64 - n as f64
    }
}

/// Refuses fields under 3 x 3 pixels or with a value that is not finite.
fn check(z: &Array2<f32>) -> Result<(), FractalError> {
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
    Ok(())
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
    check(z)?;
    let z = level(z, levelling);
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
/// `Std`: the amplitude spectrum `|Z|` (without the zero frequency) is summed over 360 angular bins
/// of half a degree by the direction of each frequency, `atan2(-fy, fx)` (y up, so angles are
/// counter-clockwise on the image); `Std` is the lower edge of the bin of the largest sum, in [0,
/// 180): the direction of the dominant wave vector, the lay running perpendicular to it. Heights
/// varying along x (ridges along the columns) give 0, along y (ridges along the rows) 90.
pub fn texture(z: &Array2<f32>, options: &TextureOptions) -> Result<Texture, FractalError> {
    texture_and_radial_psd(z, options).map(|(t, _)| t)
}

/// [`texture`] and the field's radial PSD, from one FFT.
fn texture_and_radial_psd(
    z: &Array2<f32>,
    options: &TextureOptions,
) -> Result<(Texture, RadialPsd), FractalError> {
    check_steps(options.dx, options.dy)?;
    let z = levelled(z, options.levelling)?;
    let (rows, cols) = z.dim();
    let n = (rows * cols) as f64;
    // Sums of |z|, z^2, z^3, z^4, and the extremes, by blocks of rows.
    let (mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0);
    let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
    for b in row_blocks(rows, |range| {
        let mut acc = [0.0, 0.0, 0.0, 0.0, f64::NEG_INFINITY, f64::INFINITY];
        for r in range {
            for &v in z.row(r) {
                let v2 = v * v;
                acc[0] += v.abs();
                acc[1] += v2;
                acc[2] += v2 * v;
                acc[3] += v2 * v2;
                acc[4] = acc[4].max(v);
                acc[5] = acc[5].min(v);
            }
        }
        acc
    }) {
        s1 += b[0];
        s2 += b[1];
        s3 += b[2];
        s4 += b[3];
        hi = hi.max(b[4]);
        lo = lo.min(b[5]);
    }
    let sq = (s2 / n).sqrt();
    let (sdq, sdr) = slopes(&z, options.dx, options.dy);
    let padded = PaddedSpectrum::of(&z);
    let std = texture_direction(&padded, options.dx, options.dy);
    let radial = radial_psd(&padded, options.dx, options.dy);
    let acf = padded.autocorrelation();
    let (sal, str) = autocorrelation_lengths(&acf, options.dx, options.dy);
    let texture = Texture {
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
    };
    Ok((texture, radial))
}

/// `(Sdq, Sdr %)`. `Sdq` from forward differences, `gx` over the `rows x (cols - 1)` horizontal
/// pairs and `gy` over the `(rows - 1) x cols` vertical ones, each squared slope averaged over its
/// own pairs; `Sdr` from the `(rows - 1) x (cols - 1)` cells, each cell's area the mean of its two
/// triangulations (ISO 25178-2:2021, D.15), over the projected area.
fn slopes(z: &Array2<f64>, dx: f64, dy: f64) -> (f64, f64) {
    let (rows, cols) = z.dim();
    // Twice the area of the triangle spanned by (dx, 0, a) and (0, dy, b).
    let twice = |a: f64, b: f64| ((dy * a).powi(2) + (dx * b).powi(2) + (dx * dy).powi(2)).sqrt();
    let (mut gx2, mut gy2, mut area) = (0.0, 0.0, 0.0);
    for block in row_blocks(rows, |range| {
        let mut acc = [0.0; 3];
        for r in range {
            for c in 0..cols {
                let v = z[[r, c]];
                if c + 1 < cols {
                    acc[0] += ((z[[r, c + 1]] - v) / dx).powi(2);
                }
                if r + 1 < rows {
                    acc[1] += ((z[[r + 1, c]] - v) / dy).powi(2);
                    if c + 1 < cols {
                        let (z01, z10, z11) = (z[[r, c + 1]], z[[r + 1, c]], z[[r + 1, c + 1]]);
                        let (xb, xt, yl, yr) = (z01 - v, z11 - z10, z10 - v, z11 - z01);
                        acc[2] +=
                            0.25 * (twice(xb, yl) + twice(xb, yr) + twice(xt, yr) + twice(xt, yl));
                    }
                }
            }
        }
        acc
    }) {
        gx2 += block[0];
        gy2 += block[1];
        area += block[2];
    }
    let sdq = (gx2 / (rows * (cols - 1)) as f64 + gy2 / ((rows - 1) * cols) as f64).sqrt();
    let projected = ((rows - 1) * (cols - 1)) as f64 * dx * dy;
    (sdq, 100.0 * (area / projected - 1.0))
}

/// The linear autocorrelation of the levelled heights `z`: each lag's sum of products over its
/// overlapping pairs, divided by their number and by the zero lag's value; centred: element
/// `[rows - 1 + ty][cols - 1 + tx]` holds `f(tx, ty)`, a `(2 rows - 1) x (2 cols - 1)` array with
/// `f = 1` at its centre.
pub fn autocorrelation(z: &Array2<f64>) -> Array2<f64> {
    PaddedSpectrum::of(z).autocorrelation().centred()
}

/// `(Sal, Str)` from the autocorrelation `acf` along [`ACF_RAYS`] rays.
fn autocorrelation_lengths(acf: &Autocorrelation, dx: f64, dy: f64) -> (f64, f64) {
    let (rows, cols) = (acf.rows, acf.cols);
    let (cy, cx) = ((rows - 1) as f64, (cols - 1) as f64);
    let at = |x: f64, y: f64| -> f64 {
        // Bilinear interpolation at (x, y) of the centred array; the caller keeps it inside.
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (tx, ty) = (x0 as i64 - (cols as i64 - 1), y0 as i64 - (rows as i64 - 1));
        let (tx1, ty1) = ((tx + 1).min(cols as i64 - 1), (ty + 1).min(rows as i64 - 1));
        let v00 = acf.at(tx, ty);
        let v01 = acf.at(tx1, ty);
        let v10 = acf.at(tx, ty1);
        let v11 = acf.at(tx1, ty1);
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

/// `Std`, degrees in [0, 180), from the field's padded spectrum (see [`texture`]).
fn texture_direction(spectrum: &PaddedSpectrum, dx: f64, dy: f64) -> f64 {
    let bins = spectrum.fold_half_plane(
        (dx, dy),
        || vec![0.0; ANGULAR_BINS],
        |bins, fx, fy, w, p| {
            if fx == 0.0 && fy == 0.0 {
                return;
            }
            // Single precision is ample for half-degree bins.
            let angle = (-fy as f32)
                .atan2(fx as f32)
                .rem_euclid(std::f32::consts::PI);
            let b = ((angle / std::f32::consts::PI * ANGULAR_BINS as f32) as usize)
                .min(ANGULAR_BINS - 1);
            // The amplitude |Z|, as ISO 25178-2:2021 defines the angular spectrum (and surfalize
            // sums it); the power |Z|^2 would let one strong peak outweigh a broad texture.
            bins[b] += w * p.sqrt();
        },
        |a, b| add_into(a, &b),
    );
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
    180.0 * peak as f64 / ANGULAR_BINS as f64
}

/// The power spectral density of `z` after `levelling`, with lateral steps `dx`, `dy` (see the
/// module documentation for the normalisation and units).
pub fn psd(z: &Array2<f32>, levelling: Levelling, dx: f64, dy: f64) -> Result<Psd, FractalError> {
    check_steps(dx, dy)?;
    let z = levelled(z, levelling)?;
    let (rows, cols) = z.dim();
    let spectrum = PaddedSpectrum::of(&z);
    let scale = psd_scale(rows, cols, dx, dy);
    Ok(Psd {
        psd_2d: spectrum.power().mapv(|p| p * scale),
        dfx: 1.0 / (cols as f64 * dx),
        dfy: 1.0 / (rows as f64 * dy),
        radial: radial_psd(&spectrum, dx, dy),
    })
}

/// The factor from `|Z|^2` to the PSD: `dx dy / (rows cols)`.
fn psd_scale(rows: usize, cols: usize, dx: f64, dy: f64) -> f64 {
    dx * dy / (rows * cols) as f64
}

/// The radial PSD from the field's padded spectrum: rings of width `max(dfx, dfy)` centred on
/// multiples of it.
fn radial_psd(spectrum: &PaddedSpectrum, dx: f64, dy: f64) -> RadialPsd {
    let (rows, cols) = (spectrum.rows, spectrum.cols);
    let scale = psd_scale(rows, cols, dx, dy);
    let (dfx, dfy) = (1.0 / (cols as f64 * dx), 1.0 / (rows as f64 * dy));
    let ring = dfx.max(dfy);
    let rings = ((signed(cols / 2, cols) * dfx).hypot(signed(rows / 2, rows) * dfy) / ring).round()
        as usize
        + 1;
    // Per ring: the sum of frequencies, of PSD, and the samples (each weighted as it counts).
    let (sum_f, sum_p, count) = spectrum.fold_half_plane(
        (dx, dy),
        || (vec![0.0; rings], vec![0.0; rings], vec![0.0; rings]),
        |(f_sum, p_sum, n), fx, fy, w, p| {
            let f = (fx * fx + fy * fy).sqrt();
            let b = ((f / ring + 0.5) as usize).min(rings - 1);
            f_sum[b] += w * f;
            p_sum[b] += w * p * scale;
            n[b] += w;
        },
        |a, b| {
            add_into(&mut a.0, &b.0);
            add_into(&mut a.1, &b.1);
            add_into(&mut a.2, &b.2);
        },
    );
    let mut radial = RadialPsd {
        frequency: Vec::new(),
        psd: Vec::new(),
        samples: Vec::new(),
    };
    for b in 0..rings {
        if count[b] > 0.0 {
            radial.frequency.push(sum_f[b] / count[b]);
            radial.psd.push(sum_p[b] / count[b]);
            radial.samples.push(count[b] as usize);
        }
    }
    radial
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

/// The texture of a height field with its lateral scale: what `semvis surface` prints and
/// `analyze` records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceTexture {
    /// The ISO 25178-2 parameters.
    #[serde(flatten)]
    pub texture: Texture,
    /// The lateral unit of `Sal`, `Sdq` and the PSD: `um` when the pixel size is known, else
    /// `px`.
    pub lateral_unit: String,
    /// The sampling step in that unit.
    pub step: f64,
    /// The band of radial frequencies of the PSD's slope ([`psd_band`]), 1 / lateral unit.
    pub psd_band: [f64; 2],
    /// The radial PSD's log-log slope over that band (`None` when it holds fewer than two
    /// rings).
    pub psd_slope: Option<f64>,
    /// The Hurst exponent of that slope, `-(slope + 2) / 2` (self-affine surfaces: `P ~
    /// f^-(2H + 2)`).
    pub psd_hurst: Option<f64>,
    /// The radial PSD (not serialised: `--psd` writes it as CSV; empty when read back).
    #[serde(skip)]
    pub radial_psd: RadialPsd,
}

/// The band of radial frequencies the PSD's slope is fitted over, 1 / lateral unit, for a PSD of
/// frequency steps `dfx`, `dfy` and a sampling step `step`: from four ring widths (the lowest rings hold few samples and the field's size) to half the Nyquist
/// frequency (the pixel's own blur and noise).
pub fn psd_band(dfx: f64, dfy: f64, step: f64) -> (f64, f64) {
    (4.0 * dfx.max(dfy), 0.25 / step)
}

/// [`texture`] and [`psd`] of a height field of square pixels of `pixel_size_m` metres (`None`:
/// lateral lengths in pixels).
pub fn surface_texture(
    heights: &Array2<f32>,
    pixel_size_m: Option<f64>,
    levelling: Levelling,
) -> Result<SurfaceTexture, FractalError> {
    let (step, lateral_unit) = match pixel_size_m {
        Some(p) => (p * 1e6, "um".to_string()),
        None => (1.0, "px".to_string()),
    };
    let (texture, radial) = texture_and_radial_psd(
        heights,
        &TextureOptions {
            levelling,
            dx: step,
            dy: step,
        },
    )?;
    let (rows, cols) = heights.dim();
    let (lo, hi) = psd_band(1.0 / (cols as f64 * step), 1.0 / (rows as f64 * step), step);
    let psd_slope = radial.slope(lo, hi).map(|f| f.slope);
    Ok(SurfaceTexture {
        texture,
        lateral_unit,
        step,
        psd_band: [lo, hi],
        psd_slope,
        psd_hurst: psd_slope.map(|s| -(s + 2.0) / 2.0),
        radial_psd: radial,
    })
}

impl RadialPsd {
    /// The radial PSD as CSV: `frequency_per_<unit>,psd,samples` (PSD in height^2 x unit^2).
    pub fn csv(&self, lateral_unit: &str) -> String {
        let mut out = format!("frequency_per_{lateral_unit},psd,samples\n");
        for ((f, p), n) in self.frequency.iter().zip(&self.psd).zip(&self.samples) {
            out.push_str(&format!("{f},{p},{n}\n"));
        }
        out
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
        // Heights varying along x: the dominant wave vector points along x (the lay, along y).
        assert_eq!(t.std, 0.0);
        // Along the rows, 90 degrees; along x and down the rows together (y up), 135.
        let along_y = field(128, 128, |_, y| (2.0 * PI * y / 16.0).sin());
        let diagonal = field(128, 128, |x, y| (2.0 * PI * (x + y) / 16.0).sin());
        for (z, want) in [(along_y, 90.0), (diagonal, 135.0)] {
            assert_eq!(texture(&z, &TextureOptions::default()).unwrap().std, want);
        }
        // Slopes: A 2 pi / L cos(...), rms A 2 pi / (L sqrt 2) in height per length.
        let sdq = a * 2.0 * PI / (16.0 * 2f64.sqrt());
        assert!((t.sdq - sdq).abs() < 0.01 * sdq, "Sdq {} vs {sdq}", t.sdq);
    }

    #[test]
    fn a_tilted_plane_levelled_has_no_height() {
        let z = field(40, 50, |x, y| 3.0 + 0.25 * x - 0.5 * y);
        let flat = level(&z, Levelling::Plane);
        assert!(
            flat.iter().all(|v| v.abs() < 1e-5),
            "a plane is its own form"
        );
        // A quadratic form is removed by poly:2, not by the plane.
        let bowl = field(40, 50, |x, y| 0.01 * (x - 20.0).powi(2) + 0.02 * x * y);
        let z = bowl;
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
        let z = field(5, 7, |x, y| (x * 1.3 + y * y * 0.7).sin()).mapv(f64::from);
        let acf = autocorrelation(&z);
        // Each lag's sum over its overlapping pairs, divided by their number, over the zero lag's.
        let zero: f64 = z.iter().map(|v| v * v).sum::<f64>() / 35.0;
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
                let pairs = ((5 - ty.abs()) * (7 - tx.abs())) as f64;
                let want = s / pairs / zero;
                let got = acf[[(ty + 4) as usize, (tx + 6) as usize]];
                // Each lag is stored in single precision: relative 6e-8.
                assert!(
                    (got - want).abs() <= 1e-7 * want.abs() + 1e-12,
                    "({tx}, {ty}): {got} vs {want}"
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
