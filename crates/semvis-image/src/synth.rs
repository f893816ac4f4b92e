//! Synthetic height fields of known roughness: exact fractional Gaussian noise (fGn), its running
//! sum fractional Brownian motion (fBm), and fBm surfaces.
//!
//! # How the series are made
//! [`fractional_gaussian_noise`] uses the Davies-Harte (circulant embedding) method, which is exact:
//! the autocovariance of the output is, up to floating-point rounding, that of unit-variance fGn,
//! `gamma(k) = 0.5 (|k+1|^2H - 2|k|^2H + |k-1|^2H)`. The covariance sequence `gamma(0..=m)` is
//! embedded in a symmetric circulant matrix of size `2m` (`m` the power of two `>= n`), whose
//! eigenvalues are the FFT of its first row; they are non-negative for fGn at every `H` in (0, 1)
//! (Craigmile 2003), so a Gaussian vector with that circulant covariance is the FFT of independent
//! complex Gaussians scaled by the square roots of the eigenvalues, and its first `n` entries have
//! exactly the fGn covariance.
//!
//! # How the surfaces are made
//! * [`fbm_surface`] is the surface of the Hurst tests: ONE fBm path of `rows * cols` points cut into
//!   rows of `cols` points, row-major (row `r` is points `r*cols .. (r+1)*cols` of the path). Each row
//!   is an exact fBm path, and laying the rows end to end again (the article's 3D method) gives back
//!   the whole path with no jumps at the joins. Columns are not fBm: this is a test surface for
//!   row-wise estimators, not an isotropic texture.
//! * [`fbm_surface_spectral`] is a genuinely 2D, isotropic fBm-like surface made by spectral
//!   synthesis (Fourier filtering): white Gaussian noise on a periodic power-of-two grid is given the
//!   power spectrum `|k|^-(2H + 2)` and transformed back; the top-left `rows x cols` window is
//!   returned, scaled to zero mean and unit standard deviation. It is approximate (periodic, with the
//!   lowest frequencies only partly represented), so estimators recover `H` on it less exactly than on
//!   [`fbm_surface`].
//!
//! All generators are deterministic for a given seed (ChaCha8).

use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rustfft::{num_complex::Complex, FftPlanner};

/// Why a synthetic series cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthError {
    /// The Hurst exponent must lie strictly between 0 and 1.
    #[error("Hurst exponent {0} is outside the open interval (0, 1)")]
    HurstOutOfRange(f64),
    /// The circulant embedding had a clearly negative eigenvalue (cannot happen for fGn; guards
    /// against rounding trouble at extreme sizes).
    #[error(
        "circulant embedding of fGn with H = {hurst} and n = {n} is not non-negative definite"
    )]
    NotEmbeddable {
        /// Hurst exponent asked for.
        hurst: f64,
        /// Length asked for.
        n: usize,
    },
    /// The surface has more points than this generator allows (2^30).
    #[error("surface of {rows} x {cols} points is too large to synthesise (limit 2^30 points)")]
    TooLarge {
        /// Rows asked for.
        rows: usize,
        /// Columns asked for.
        cols: usize,
    },
}

/// Autocovariance of unit-variance fGn with Hurst exponent `hurst` at lag `k` (in samples):
/// `0.5 (|k+1|^2H - 2|k|^2H + |k-1|^2H)`.
pub fn fgn_autocovariance(k: usize, hurst: f64) -> f64 {
    let h2 = 2.0 * hurst;
    let k = k as f64;
    0.5 * ((k + 1.0).powf(h2) - 2.0 * k.powf(h2) + (k - 1.0).abs().powf(h2))
}

fn check_hurst(hurst: f64) -> Result<(), SynthError> {
    if hurst > 0.0 && hurst < 1.0 {
        Ok(())
    } else {
        Err(SynthError::HurstOutOfRange(hurst))
    }
}

/// Exact fractional Gaussian noise of length `n` (unit variance, zero mean) by Davies-Harte.
///
/// # Panics
/// If `hurst` is not in (0, 1) (a programming error); use [`try_fractional_gaussian_noise`] to get
/// an error instead.
pub fn fractional_gaussian_noise(n: usize, hurst: f64, seed: u64) -> Vec<f64> {
    try_fractional_gaussian_noise(n, hurst, seed).unwrap_or_else(|e| panic!("{e}"))
}

/// Exact fractional Gaussian noise of length `n` (unit variance, zero mean) by Davies-Harte; an
/// error for `hurst` outside (0, 1). `n = 0` gives an empty series.
pub fn try_fractional_gaussian_noise(
    n: usize,
    hurst: f64,
    seed: u64,
) -> Result<Vec<f64>, SynthError> {
    check_hurst(hurst)?;
    if n == 0 {
        return Ok(Vec::new());
    }
    if n == 1 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        return Ok(vec![StandardNormal.sample(&mut rng)]);
    }
    let eig = circulant_eigenvalues(n, hurst)?;
    let size = eig.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // With V_j = sqrt(lambda_j / M) (Z_j + i Z'_j), the real part of FFT(V) has covariance
    // (1/M) sum_j lambda_j cos(2 pi j k / M) = c_k, the circulant's first row.
    let mut re = vec![0.0; size];
    let mut im = vec![0.0; size];
    for j in 0..size {
        let s = (eig[j] / size as f64).sqrt();
        let a: f64 = StandardNormal.sample(&mut rng);
        let b: f64 = StandardNormal.sample(&mut rng);
        re[j] = s * a;
        im[j] = s * b;
    }
    fft_in_place(&mut re, &mut im, false);
    re.truncate(n);
    Ok(re)
}

/// Eigenvalues of the circulant embedding of fGn covariances of length `n >= 2`: size `2m`, `m` the
/// power of two `>= n`; tiny negative values from rounding are set to zero.
fn circulant_eigenvalues(n: usize, hurst: f64) -> Result<Vec<f64>, SynthError> {
    let m = n.next_power_of_two();
    let size = 2 * m;
    let mut re = vec![0.0; size];
    let mut im = vec![0.0; size];
    // k^2H once per lag (not three times): gamma(k) = (p[k+1] - 2 p[k] + p[k-1]) / 2, the same
    // arithmetic as fgn_autocovariance.
    let h2 = 2.0 * hurst;
    let p: Vec<f64> = (0..=m + 1).map(|k| (k as f64).powf(h2)).collect();
    for (j, r) in re.iter_mut().enumerate() {
        let lag = if j <= m { j } else { size - j };
        *r = if lag == 0 {
            1.0
        } else {
            0.5 * (p[lag + 1] - 2.0 * p[lag] + p[lag - 1])
        };
    }
    fft_in_place(&mut re, &mut im, false);
    for l in re.iter_mut() {
        if *l < 0.0 {
            if *l < -1e-9 * size as f64 {
                return Err(SynthError::NotEmbeddable { hurst, n });
            }
            *l = 0.0;
        }
    }
    Ok(re)
}

/// Fractional Brownian motion of `n` points: the running sum of [`fractional_gaussian_noise`] of the
/// same `n`, `hurst` and `seed`, starting at the first increment (`B[0] = X[0]`, not 0).
///
/// # Panics
/// If `hurst` is not in (0, 1); see [`try_fractional_brownian_motion`].
pub fn fractional_brownian_motion(n: usize, hurst: f64, seed: u64) -> Vec<f64> {
    try_fractional_brownian_motion(n, hurst, seed).unwrap_or_else(|e| panic!("{e}"))
}

/// Fractional Brownian motion of `n` points (see [`fractional_brownian_motion`]); an error for
/// `hurst` outside (0, 1).
pub fn try_fractional_brownian_motion(
    n: usize,
    hurst: f64,
    seed: u64,
) -> Result<Vec<f64>, SynthError> {
    let mut x = try_fractional_gaussian_noise(n, hurst, seed)?;
    let mut acc = 0.0;
    for v in x.iter_mut() {
        acc += *v;
        *v = acc;
    }
    Ok(x)
}

/// A `rows x cols` surface cut from ONE fBm path of `rows * cols` points, row-major (see the module
/// docs): heights in units of the increments' standard deviation.
///
/// # Panics
/// If `hurst` is not in (0, 1) or the surface exceeds 2^30 points; see [`try_fbm_surface`].
pub fn fbm_surface(rows: usize, cols: usize, hurst: f64, seed: u64) -> Array2<f32> {
    try_fbm_surface(rows, cols, hurst, seed).unwrap_or_else(|e| panic!("{e}"))
}

/// A surface cut from one fBm path (see [`fbm_surface`]); an error for `hurst` outside (0, 1) or
/// more than 2^30 points.
pub fn try_fbm_surface(
    rows: usize,
    cols: usize,
    hurst: f64,
    seed: u64,
) -> Result<Array2<f32>, SynthError> {
    let n = rows
        .checked_mul(cols)
        .filter(|&n| n <= 1 << 30)
        .ok_or(SynthError::TooLarge { rows, cols })?;
    let path = try_fractional_brownian_motion(n, hurst, seed)?;
    let data = path.into_iter().map(|v| v as f32).collect();
    Ok(Array2::from_shape_vec((rows, cols), data).expect("rows * cols points"))
}

/// A genuinely 2D, isotropic fBm-like surface of `rows x cols` points by spectral synthesis (see the
/// module docs): zero mean, unit standard deviation (dimensionless).
///
/// # Panics
/// If `hurst` is not in (0, 1) or the surface is too large; see [`try_fbm_surface_spectral`].
pub fn fbm_surface_spectral(rows: usize, cols: usize, hurst: f64, seed: u64) -> Array2<f32> {
    try_fbm_surface_spectral(rows, cols, hurst, seed).unwrap_or_else(|e| panic!("{e}"))
}

/// Spectral-synthesis fBm surface (see [`fbm_surface_spectral`]); an error for `hurst` outside
/// (0, 1) or a grid of more than 2^30 points.
pub fn try_fbm_surface_spectral(
    rows: usize,
    cols: usize,
    hurst: f64,
    seed: u64,
) -> Result<Array2<f32>, SynthError> {
    check_hurst(hurst)?;
    let too_large = SynthError::TooLarge { rows, cols };
    if rows == 0 || cols == 0 {
        return Ok(Array2::zeros((rows, cols)));
    }
    let (pr, pc) = (rows.next_power_of_two(), cols.next_power_of_two());
    if !matches!(pr.checked_mul(pc), Some(n) if n <= 1 << 30) {
        return Err(too_large);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut re = vec![0.0; pr * pc];
    let mut im = vec![0.0; pr * pc];
    // Amplitude |k|^-(H + 1) gives power |k|^-(2H + 2), the spectrum of isotropic 2D fBm.
    let beta_half = hurst + 1.0;
    for y in 0..pr {
        let ky = signed_freq(y, pr) / pr as f64;
        for x in 0..pc {
            let kx = signed_freq(x, pc) / pc as f64;
            let k = (kx * kx + ky * ky).sqrt();
            if k == 0.0 {
                continue; // the mean is set afterwards
            }
            let amp = k.powf(-beta_half);
            let a: f64 = StandardNormal.sample(&mut rng);
            let b: f64 = StandardNormal.sample(&mut rng);
            re[y * pc + x] = amp * a;
            im[y * pc + x] = amp * b;
        }
    }
    fft_2d(&mut re, &mut im, pr, pc, true);
    // The real part of the transform of complex white noise filtered this way is a real Gaussian
    // field with the wanted spectrum.
    let mut out = Array2::from_shape_fn((rows, cols), |(y, x)| re[y * pc + x]);
    let n = out.len() as f64;
    let mean = out.sum() / n;
    let var = out.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let sd = if var > 0.0 { var.sqrt() } else { 1.0 };
    out.mapv_inplace(|v| (v - mean) / sd);
    Ok(out.mapv(|v| v as f32))
}

/// Frequency index `i` of an FFT of length `n`, as a signed integer in [-n/2, n/2).
fn signed_freq(i: usize, n: usize) -> f64 {
    if i < n.div_ceil(2) {
        i as f64
    } else {
        i as f64 - n as f64
    }
}

/// In-place FFT (rustfft) of a complex sequence held as separate real and imaginary parts; the
/// length must be a power of two (the sizes used here). Forward: `X_k = sum_j x_j e^{-2 pi i jk/N}`;
/// inverse uses `+i` and is not scaled.
pub(crate) fn fft_in_place(re: &mut [f64], im: &mut [f64], inverse: bool) {
    let n = re.len();
    assert_eq!(n, im.len());
    assert!(n.is_power_of_two(), "FFT length {n} is not a power of two");
    if n <= 1 {
        return;
    }
    let mut buf: Vec<Complex<f64>> = re
        .iter()
        .zip(im.iter())
        .map(|(&a, &b)| Complex::new(a, b))
        .collect();
    // One planner per thread keeps the twiddle tables of the sizes already used.
    thread_local! {
        static PLANNER: std::cell::RefCell<FftPlanner<f64>> = std::cell::RefCell::new(FftPlanner::new());
    }
    let fft = PLANNER.with(|p| {
        let mut p = p.borrow_mut();
        if inverse {
            p.plan_fft_inverse(n)
        } else {
            p.plan_fft_forward(n)
        }
    });
    fft.process(&mut buf);
    for ((r, i), c) in re.iter_mut().zip(im.iter_mut()).zip(&buf) {
        *r = c.re;
        *i = c.im;
    }
}

/// 2D FFT (rows then columns) of a row-major `rows x cols` grid; both sizes powers of two.
fn fft_2d(re: &mut [f64], im: &mut [f64], rows: usize, cols: usize, inverse: bool) {
    for r in 0..rows {
        let s = r * cols..(r + 1) * cols;
        fft_in_place(&mut re[s.clone()], &mut im[s], inverse);
    }
    let mut cr = vec![0.0; rows];
    let mut ci = vec![0.0; rows];
    for c in 0..cols {
        for r in 0..rows {
            cr[r] = re[r * cols + c];
            ci[r] = im[r * cols + c];
        }
        fft_in_place(&mut cr, &mut ci, inverse);
        for r in 0..rows {
            re[r * cols + c] = cr[r];
            im[r * cols + c] = ci[r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Naive DFT, the definition written out.
    fn dft(re: &[f64], im: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = re.len();
        let mut or = vec![0.0; n];
        let mut oi = vec![0.0; n];
        for k in 0..n {
            for j in 0..n {
                let a = -2.0 * PI * (j * k) as f64 / n as f64;
                or[k] += re[j] * a.cos() - im[j] * a.sin();
                oi[k] += re[j] * a.sin() + im[j] * a.cos();
            }
        }
        (or, oi)
    }

    #[test]
    fn fft_matches_the_naive_dft() {
        let re0: Vec<f64> = (0..16).map(|i| ((i * 7) % 5) as f64 - 1.5).collect();
        let im0: Vec<f64> = (0..16).map(|i| ((i * 3) % 4) as f64 * 0.25).collect();
        let (er, ei) = dft(&re0, &im0);
        let (mut re, mut im) = (re0.clone(), im0.clone());
        fft_in_place(&mut re, &mut im, false);
        for k in 0..16 {
            assert!((re[k] - er[k]).abs() < 1e-10 && (im[k] - ei[k]).abs() < 1e-10);
        }
        // Inverse undoes forward up to the factor N.
        fft_in_place(&mut re, &mut im, true);
        for k in 0..16 {
            assert!((re[k] / 16.0 - re0[k]).abs() < 1e-12 && (im[k] / 16.0 - im0[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn autocovariance_formula_by_hand() {
        // H = 0.5: white noise. H = 1: gamma(1) = 0.5 (4 - 2) = 1.
        assert_eq!(fgn_autocovariance(0, 0.5), 1.0);
        assert!(fgn_autocovariance(1, 0.5).abs() < 1e-15);
        assert!(fgn_autocovariance(3, 0.5).abs() < 1e-15);
        // H = 0.75, lag 1: 0.5 (2^1.5 - 2) = 0.41421...
        assert!((fgn_autocovariance(1, 0.75) - (2f64.sqrt() - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn circulant_embedding_reproduces_the_covariance_exactly() {
        // The covariance of the generator is (1/M) sum_j lambda_j cos(2 pi j k / M); it must equal
        // gamma(k) for every lag k < n, which is what makes Davies-Harte exact.
        for &h in &[0.2, 0.5, 0.8, 0.95] {
            let n = 50;
            let eig = circulant_eigenvalues(n, h).unwrap();
            let m = eig.len();
            assert!(eig.iter().all(|&l| l >= 0.0));
            for k in 0..n {
                let c: f64 = eig
                    .iter()
                    .enumerate()
                    .map(|(j, l)| l * (2.0 * PI * (j * k) as f64 / m as f64).cos())
                    .sum::<f64>()
                    / m as f64;
                assert!((c - fgn_autocovariance(k, h)).abs() < 1e-12, "H={h} k={k}");
            }
        }
    }

    #[test]
    fn sample_autocovariance_matches_theory_within_sampling_error() {
        // 16 independent series; the across-seed standard error absorbs long memory at high H.
        let (n, seeds) = (1 << 14, 16u64);
        for &h in &[0.2, 0.5, 0.7, 0.9] {
            for k in 0..4 {
                let est: Vec<f64> = (0..seeds)
                    .map(|s| {
                        let x = fractional_gaussian_noise(n, h, 1000 + s);
                        // Known mean 0: no bias from estimating the mean.
                        (0..n - k).map(|t| x[t] * x[t + k]).sum::<f64>() / (n - k) as f64
                    })
                    .collect();
                let mean = est.iter().sum::<f64>() / seeds as f64;
                let var = est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64;
                let se = (var / seeds as f64).sqrt();
                let truth = fgn_autocovariance(k, h);
                assert!(
                    (mean - truth).abs() < 4.0 * se + 1e-3,
                    "H={h} lag {k}: {mean} vs {truth} (se {se})"
                );
            }
        }
    }

    #[test]
    fn half_gives_white_noise() {
        let n = 1 << 16;
        let x = fractional_gaussian_noise(n, 0.5, 7);
        let var = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt());
        for k in 1..4 {
            let r = (0..n - k).map(|t| x[t] * x[t + k]).sum::<f64>() / n as f64;
            assert!(r.abs() < 4.0 / (n as f64).sqrt(), "lag {k}: {r}");
        }
    }

    #[test]
    fn deterministic_and_seed_dependent() {
        assert_eq!(
            fractional_gaussian_noise(100, 0.3, 5),
            fractional_gaussian_noise(100, 0.3, 5)
        );
        assert_ne!(
            fractional_gaussian_noise(100, 0.3, 5),
            fractional_gaussian_noise(100, 0.3, 6)
        );
        assert_eq!(fractional_gaussian_noise(0, 0.3, 5), Vec::<f64>::new());
        assert_eq!(fractional_gaussian_noise(1, 0.3, 5).len(), 1);
    }

    #[test]
    fn fbm_is_the_running_sum_and_the_surface_is_its_rows() {
        let x = fractional_gaussian_noise(12, 0.7, 3);
        let b = fractional_brownian_motion(12, 0.7, 3);
        assert!((b[0] - x[0]).abs() < 1e-15);
        for i in 1..12 {
            assert!((b[i] - b[i - 1] - x[i]).abs() < 1e-12);
        }
        let s = fbm_surface(3, 4, 0.7, 3);
        for r in 0..3 {
            for c in 0..4 {
                assert_eq!(s[[r, c]], b[r * 4 + c] as f32);
            }
        }
    }

    #[test]
    fn bad_hurst_is_an_error() {
        for h in [0.0, 1.0, -0.1, f64::NAN] {
            assert!(matches!(
                try_fractional_gaussian_noise(10, h, 1),
                Err(SynthError::HurstOutOfRange(_))
            ));
        }
        assert!(matches!(
            try_fbm_surface(1 << 20, 1 << 20, 0.5, 1),
            Err(SynthError::TooLarge { .. })
        ));
    }

    #[test]
    fn spectral_surface_is_standardised_and_rougher_for_low_hurst() {
        // Mean squared difference of neighbours relative to the variance grows as H falls (rougher
        // surface), for the same seed.
        let rough = |h: f64| {
            let s = fbm_surface_spectral(64, 48, h, 11);
            assert_eq!(s.dim(), (64, 48));
            let n = s.len() as f64;
            let mean = s.iter().map(|&v| v as f64).sum::<f64>() / n;
            let var = s.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
            assert!(mean.abs() < 1e-5 && (var - 1.0).abs() < 1e-4);
            let mut d = 0.0;
            for r in 0..64 {
                for c in 1..48 {
                    d += ((s[[r, c]] - s[[r, c - 1]]) as f64).powi(2);
                }
            }
            d / (64.0 * 47.0)
        };
        let (a, b) = (rough(0.2), rough(0.8));
        assert!(a > 2.0 * b, "{a} vs {b}");
    }
}
