//! Filters applied to a micrograph before a phase is thresholded: Gaussian denoising and the
//! flat-field correction of a smooth background by a polynomial fitted to the matrix.
//!
//! Both keep the grey scale: the Gaussian is normalised, and the background correction adds the
//! fitted surface's mean back, so a threshold in grey levels means the same before and after.

use crate::threshold::otsu;
use ndarray::Array2;

/// Mirror index of `i` into `0..n` with the edge sample repeated (`d c b a | a b c d | d c b a`,
/// SciPy's `reflect` mode).
fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    let period = 2 * n;
    let mut k = i.rem_euclid(period);
    if k >= n {
        k = period - 1 - k;
    }
    k as usize
}

/// The normalised Gaussian kernel of `sigma` pixels, radius `ceil(4 sigma)` (SciPy's truncate 4).
fn kernel(sigma: f64) -> Vec<f64> {
    let r = (4.0 * sigma).ceil() as isize;
    let mut k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// Gaussian smoothing of `z` with standard deviation `sigma` pixels (> 0), separable (rows, then
/// columns), edges reflected, sums in f64: `O(sigma)` per pixel.
pub fn gaussian(z: &Array2<f32>, sigma: f64) -> Array2<f32> {
    let (h, w) = z.dim();
    if h == 0 || w == 0 || sigma.is_nan() || sigma <= 0.0 {
        return z.clone();
    }
    use rayon::prelude::*;
    let k = kernel(sigma);
    let r = (k.len() / 2) as isize;
    let z = z.as_standard_layout();
    let src = z.as_slice().expect("standard layout");
    // Rows: each row padded by reflection once, then a straight dot product per pixel. Rows in
    // parallel: each output is computed as on one thread, so the result does not depend on it.
    let mut rows = vec![0.0f64; h * w];
    rows.par_chunks_mut(w).zip(src.par_chunks(w)).for_each_init(
        || vec![0.0f64; w + 2 * r as usize],
        |padded, (out, row)| {
            for (i, p) in padded.iter_mut().enumerate() {
                *p = row[reflect(i as isize - r, w)] as f64;
            }
            for (x, o) in out.iter_mut().enumerate() {
                *o = k.iter().zip(&padded[x..]).map(|(a, b)| a * b).sum();
            }
        },
    );
    // Columns: whole rows at a time, so the inner loop runs along memory.
    let mut out = vec![0.0f32; h * w];
    out.par_chunks_mut(w).enumerate().for_each_init(
        || vec![0.0f64; w],
        |acc, (y, o)| {
            acc.fill(0.0);
            for (j, kj) in k.iter().enumerate() {
                let yy = reflect(y as isize + j as isize - r, h);
                for (a, s) in acc.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                    *a += kj * s;
                }
            }
            for (o, a) in o.iter_mut().zip(acc.iter()) {
                *o = *a as f32;
            }
        },
    );
    Array2::from_shape_vec((h, w), out).expect("the image's size")
}

/// Median filter of `z` over the (2r + 1) x (2r + 1) square around each pixel, edges reflected
/// (SciPy's `median_filter` with `size = 2r + 1`, mode `reflect`). Removes isolated outliers
/// (salt-and-pepper noise, single hot pixels) while keeping edges; `O(r^2)` per pixel, meant
/// for small radii.
pub fn median(z: &Array2<f32>, r: usize) -> Array2<f32> {
    let (h, w) = z.dim();
    if h == 0 || w == 0 || r == 0 {
        return z.clone();
    }
    let r = r as isize;
    let side = (2 * r + 1) as usize;
    let mut window = Vec::with_capacity(side * side);
    Array2::from_shape_fn((h, w), |(y, x)| {
        window.clear();
        for dy in -r..=r {
            for dx in -r..=r {
                window.push(z[[reflect(y as isize + dy, h), reflect(x as isize + dx, w)]]);
            }
        }
        let mid = window.len() / 2;
        *window.select_nth_unstable_by(mid, f32::total_cmp).1
    })
}

/// The exponents `(i, j)` of the monomials `x^i y^j` with `i + j <= degree`, by total degree.
fn exponents(degree: usize) -> Vec<(usize, usize)> {
    (0..=degree)
        .flat_map(|total| (0..=total).map(move |j| (total - j, j)))
        .collect()
}

/// `coordinate^p` for `p` in `0..=top`, for each of `n` grid positions scaled to `[-1, 1]`.
fn power_table(n: usize, top: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| {
            let c = if n > 1 {
                2.0 * i as f64 / (n - 1) as f64 - 1.0
            } else {
                0.0
            };
            (0..=top).map(|p| c.powi(p as i32)).collect()
        })
        .collect()
}

/// Solves the symmetric positive (semi)definite system `a x = b` (`n x n`, row-major) by
/// Gaussian elimination with partial pivoting; `None` when singular.
fn solve(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i * n + c].abs().total_cmp(&a[j * n + c].abs()))?;
        if a[p * n + c].abs() < 1e-12 {
            return None;
        }
        if p != c {
            for k in 0..n {
                a.swap(p * n + k, c * n + k);
            }
            b.swap(p, c);
        }
        for i in c + 1..n {
            let f = a[i * n + c] / a[c * n + c];
            for k in c..n {
                a[i * n + k] -= f * a[c * n + k];
            }
            b[i] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| a[c * n + k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c * n + c];
    }
    Some(x)
}

/// Fits `sum c_ij x^i y^j` (`i + j <= degree`, coordinates scaled to `[-1, 1]`) to the pixels of
/// `z` where `use_pixel` holds, by least squares; returns the fitted surface, or `None` when the
/// pixels do not determine it. The normal equations are summed row by row from the power sums
/// of the columns used (`sum x^p` and `sum x^p z`), `3 degree + 2` products a pixel.
pub fn fit_polynomial(
    z: &Array2<f32>,
    degree: usize,
    use_pixel: impl Fn(usize, usize) -> bool,
) -> Option<Array2<f64>> {
    let (h, w) = z.dim();
    let poly = Poly::new(h, w, degree);
    let rows: Vec<usize> = (0..h).collect();
    let cols: Vec<usize> = (0..w).collect();
    let c = poly.fit(z, &rows, &cols, use_pixel)?;
    Some(poly.surface(&c))
}

/// A polynomial surface over an `h x w` grid: its monomials and the grid's power tables.
struct Poly {
    degree: usize,
    terms: Vec<(usize, usize)>,
    xp: Vec<Vec<f64>>,
    yp: Vec<Vec<f64>>,
}

impl Poly {
    fn new(h: usize, w: usize, degree: usize) -> Poly {
        Poly {
            degree,
            terms: exponents(degree),
            xp: power_table(w, 2 * degree),
            yp: power_table(h, 2 * degree),
        }
    }

    /// Least-squares coefficients over the grid points `rows x cols` where `use_pixel` holds.
    fn fit(
        &self,
        z: &Array2<f32>,
        rows: &[usize],
        cols: &[usize],
        use_pixel: impl Fn(usize, usize) -> bool,
    ) -> Option<Vec<f64>> {
        let (degree, n) = (self.degree, self.terms.len());
        let (mut ata, mut atb) = (vec![0.0; n * n], vec![0.0; n]);
        let (mut sx, mut sv) = (vec![0.0; 2 * degree + 1], vec![0.0; degree + 1]);
        for &y in rows {
            sx.fill(0.0);
            sv.fill(0.0);
            for &x in cols {
                if !use_pixel(y, x) {
                    continue;
                }
                let v = z[[y, x]] as f64;
                let px = &self.xp[x];
                for (s, p) in sx.iter_mut().zip(px) {
                    *s += p;
                }
                for (s, p) in sv.iter_mut().zip(px) {
                    *s += p * v;
                }
            }
            let py = &self.yp[y];
            for (a, &(ia, ja)) in self.terms.iter().enumerate() {
                atb[a] += sv[ia] * py[ja];
                for (b, &(ib, jb)) in self.terms.iter().enumerate() {
                    ata[a * n + b] += sx[ia + ib] * py[ja + jb];
                }
            }
        }
        solve(ata, atb, n)
    }

    /// The surface's value at grid point `(y, x)`.
    fn at(&self, c: &[f64], y: usize, x: usize) -> f64 {
        self.terms
            .iter()
            .zip(c)
            .map(|(&(i, j), cij)| cij * self.xp[x][i] * self.yp[y][j])
            .sum()
    }

    /// The surface over the whole grid (per row, the polynomial in x: `q_i = sum_j c_ij y^j`).
    fn surface(&self, c: &[f64]) -> Array2<f64> {
        let (h, w) = (self.yp.len(), self.xp.len());
        let mut q = vec![0.0; self.degree + 1];
        let mut out = Array2::zeros((h, w));
        for y in 0..h {
            q.fill(0.0);
            for (&(i, j), cij) in self.terms.iter().zip(c) {
                q[i] += cij * self.yp[y][j];
            }
            for x in 0..w {
                out[[y, x]] = q.iter().zip(&self.xp[x]).map(|(a, b)| a * b).sum();
            }
        }
        out
    }
}

/// Refits of [`flatten_background`]: the matrix is re-chosen from the residual this many times.
pub const BACKGROUND_REFITS: usize = 3;

/// Grid points [`flatten_background`] fits to, at most (about): a smooth background is
/// determined by far fewer, so large fields are fitted on every `k`-th row and column.
pub const BACKGROUND_SAMPLES: usize = 1 << 16;

/// Flat-field correction of a smooth background: a polynomial of `degree` is fitted to the
/// matrix pixels (all pixels first, then, [`BACKGROUND_REFITS`] times, those on the matrix side
/// of Otsu's threshold of the residual: below it, or above it with `invert`, the phase being
/// dark), subtracted, and its mean added back. Fields of more than [`BACKGROUND_SAMPLES`] pixels
/// are fitted on every `k`-th row and column (`k = floor(sqrt(pixels / BACKGROUND_SAMPLES))`),
/// the correction applied to every pixel. Particles of any size survive, unlike a top-hat of a
/// fixed radius. Returns the corrected field, or `None` when the fit is undetermined.
pub fn flatten_background(z: &Array2<f32>, degree: usize, invert: bool) -> Option<Array2<f32>> {
    let (h, w) = z.dim();
    let stride = (((h * w) as f64 / BACKGROUND_SAMPLES as f64).sqrt() as usize).max(1);
    let rows: Vec<usize> = (0..h).step_by(stride).collect();
    let cols: Vec<usize> = (0..w).step_by(stride).collect();
    let poly = Poly::new(h, w, degree);
    let mut c = poly.fit(z, &rows, &cols, |_, _| true)?;
    for _ in 0..BACKGROUND_REFITS {
        let residual = Array2::from_shape_fn((rows.len(), cols.len()), |(i, j)| {
            let (y, x) = (rows[i], cols[j]);
            (z[[y, x]] as f64 - poly.at(&c, y, x)) as f32
        });
        let Ok(t) = otsu(&residual) else { break };
        // Sample (y, x) sits at (y / stride, x / stride) of the residual.
        let matrix = |y: usize, x: usize| {
            let r = residual[[y / stride, x / stride]] as f64;
            if invert {
                r > t
            } else {
                r <= t
            }
        };
        c = poly.fit(z, &rows, &cols, matrix)?;
    }
    let fit = poly.surface(&c);
    let mean = fit.mean()?;
    Some(Array2::from_shape_fn(z.dim(), |p| {
        (z[p] as f64 - fit[p] + mean) as f32
    }))
}

/// A small deterministic generator of uniforms in [0, 1) for the filters' tests (Knuth's MMIX
/// constants), shared with the morphology tests.
#[cfg(test)]
pub(crate) fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_repeats_the_edge_sample() {
        let idx: Vec<usize> = (-4..8).map(|i| reflect(i, 4)).collect();
        assert_eq!(idx, [3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0]);
    }

    /// Against the 2D convolution with the outer product of the kernel, summed pixel by pixel.
    #[test]
    fn gaussian_equals_the_brute_force_convolution() {
        let mut st = 3u64;
        for (h, w, sigma) in [(7, 9, 0.7), (12, 5, 1.5), (1, 6, 1.0), (20, 20, 2.3)] {
            let z = Array2::from_shape_fn((h, w), |_| (255.0 * lcg(&mut st)) as f32);
            let k = kernel(sigma);
            let r = (k.len() / 2) as isize;
            let g = gaussian(&z, sigma);
            for y in 0..h {
                for x in 0..w {
                    let mut s = 0.0;
                    for (a, ka) in k.iter().enumerate() {
                        for (b, kb) in k.iter().enumerate() {
                            let yy = reflect(y as isize + a as isize - r, h);
                            let xx = reflect(x as isize + b as isize - r, w);
                            s += ka * kb * z[[yy, xx]] as f64;
                        }
                    }
                    assert!(
                        (g[[y, x]] as f64 - s).abs() < 1e-3,
                        "{h}x{w} s{sigma} at {y},{x}"
                    );
                }
            }
            // Normalised: the mean of a constant field is kept exactly.
            let c = gaussian(&Array2::from_elem((h, w), 42.0f32), sigma);
            assert!(c.iter().all(|&v| (v - 42.0).abs() < 1e-4));
        }
    }

    #[test]
    fn the_median_is_worked_by_hand_and_removes_isolated_outliers() {
        // 3x3 of 1..9 with r = 1: the centre sees all nine (median 5); the corner (0,0) sees,
        // reflected, rows 0,0,1 x columns 0,0,1: 1 1 2 / 1 1 2 / 4 4 5 -> sorted median 2.
        let z = Array2::from_shape_fn((3, 3), |(y, x)| (3 * y + x + 1) as f32);
        let m = median(&z, 1);
        assert_eq!(m[[1, 1]], 5.0);
        assert_eq!(m[[0, 0]], 2.0);
        // A flat field with single hot and cold pixels comes back flat.
        let mut f = Array2::from_elem((20, 20), 100.0f32);
        for (y, x, v) in [(3, 4, 255.0), (10, 10, 0.0), (0, 19, 255.0), (19, 0, 0.0)] {
            f[[y, x]] = v;
        }
        assert!(median(&f, 1).iter().all(|&v| v == 100.0));
        // A step edge stays where it is.
        let step = Array2::from_shape_fn((10, 10), |(_, x)| if x < 5 { 0.0f32 } else { 1.0 });
        assert_eq!(median(&step, 2), step);
        assert_eq!(median(&z, 0), z);
    }

    #[test]
    fn a_polynomial_background_is_removed_and_the_particles_kept() {
        // Matrix 100 + a degree-2 gradient (x, y in [-1, 1]) of 140 grey levels; bright squares
        // of +90 of 4 to 30 pixels a side.
        let (h, w) = (96, 128);
        let bg = |y: usize, x: usize| {
            let (xs, ys) = (2.0 * x as f64 / 127.0 - 1.0, 2.0 * y as f64 / 95.0 - 1.0);
            100.0 + 40.0 * xs + 30.0 * ys + 8.0 * xs * ys + 7.0 * xs * xs
        };
        let mut z = Array2::from_shape_fn((h, w), |(y, x)| bg(y, x) as f32);
        let mut truth = 0usize;
        for (y0, x0, side) in [
            (5, 5, 4),
            (20, 40, 30),
            (60, 10, 12),
            (70, 90, 20),
            (10, 100, 6),
        ] {
            for y in y0..y0 + side {
                for x in x0..x0 + side {
                    z[[y, x]] += 90.0;
                    truth += 1;
                }
            }
        }
        let flat = flatten_background(&z, 2, false).unwrap();
        // The matrix is flat to rounding and the squares stand 90 above it.
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for ((y, x), &v) in flat.indexed_iter() {
            if (z[[y, x]] as f64 - bg(y, x)).abs() < 1.0 {
                lo = lo.min(v as f64);
                hi = hi.max(v as f64);
            }
        }
        assert!(hi - lo < 1e-3, "matrix spread {}", hi - lo);
        let t = otsu(&flat).unwrap();
        let phase = flat.iter().filter(|&&v| v as f64 > t).count();
        assert_eq!(phase, truth);
        // Without the correction, one threshold cannot separate them: the gradient (140
        // levels) exceeds the phase contrast (90).
        let t_raw = otsu(&z).unwrap();
        let raw = z.iter().filter(|&&v| v as f64 > t_raw).count();
        assert_ne!(raw, truth);
    }

    #[test]
    fn an_undetermined_fit_is_none() {
        let z = Array2::from_elem((1, 1), 5.0f32);
        assert!(fit_polynomial(&z, 2, |_, _| true).is_none());
        assert!(fit_polynomial(&z, 0, |_, _| true).is_some());
    }
}
