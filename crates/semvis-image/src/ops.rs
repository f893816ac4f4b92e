//! Operations on height fields: plane levelling and block-average resampling.

use ndarray::Array2;

/// Subtracts the least-squares plane `z = a + b·x + c·y` (x = column, y = row, in pixels).
///
/// On a full grid the centred coordinates are orthogonal, so the normal equations decouple:
/// `b = Σ(x−x̄)z / Σ(x−x̄)²`, `c` likewise, `a = z̄`. Sums are in f64. After levelling the mean is
/// zero (up to rounding) and a pure plane becomes all zeros. Returns `(a, b, c)` in height units
/// and height units per pixel.
pub fn level_plane(z: &mut Array2<f32>) -> (f64, f64, f64) {
    let (h, w) = z.dim();
    if h == 0 || w == 0 {
        return (0.0, 0.0, 0.0);
    }
    let (xm, ym) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let (mut sz, mut sxz, mut syz) = (0.0f64, 0.0f64, 0.0f64);
    for ((y, x), &v) in z.indexed_iter() {
        let v = v as f64;
        sz += v;
        sxz += (x as f64 - xm) * v;
        syz += (y as f64 - ym) * v;
    }
    let n = (h * w) as f64;
    // Σ over the grid of (x − x̄)² = h · w(w²−1)/12, and likewise for y.
    let sxx = h as f64 * w as f64 * (w as f64 * w as f64 - 1.0) / 12.0;
    let syy = w as f64 * h as f64 * (h as f64 * h as f64 - 1.0) / 12.0;
    let a = sz / n;
    let b = if sxx > 0.0 { sxz / sxx } else { 0.0 };
    let c = if syy > 0.0 { syz / syy } else { 0.0 };
    for ((y, x), v) in z.indexed_iter_mut() {
        let plane = a + b * (x as f64 - xm) + c * (y as f64 - ym);
        *v = (*v as f64 - plane) as f32;
    }
    (a - b * xm - c * ym, b, c)
}

/// Overlap weights of output cells of `s` source pixels each with the source pixels: for output
/// cell `i`, the list of `(source index, weight)` with weights summing to 1.
fn box_weights(n_out: usize, s: f64) -> Vec<Vec<(usize, f64)>> {
    (0..n_out)
        .map(|i| {
            let (a, b) = (i as f64 * s, (i + 1) as f64 * s);
            let mut w = Vec::new();
            let mut j = a.floor() as usize;
            while (j as f64) < b {
                let overlap = (b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0);
                if overlap > 1e-12 {
                    w.push((j, overlap / s));
                }
                j += 1;
            }
            w
        })
        .collect()
}

/// Resamples by block (area) averaging so that the longer side becomes `target` pixels.
///
/// Every output cell is the mean of a square of `s × s` source pixels, `s = longer side / target`
/// (fractional squares weight the partly covered pixels by their overlap), so pixels stay square
/// and the pixel size grows by `s`. The shorter side gets `floor(side / s)` cells; the uncovered
/// strip (less than one cell) at its end is dropped. The mean over the covered region is preserved
/// exactly (up to rounding), and so is the whole mean when `s` divides both sides. A target at
/// least the longer side returns the field unchanged with `s = 1`. Returns the field and `s`.
pub fn resample_block_mean(z: &Array2<f32>, target: usize) -> (Array2<f32>, f64) {
    let (h, w) = z.dim();
    let longer = h.max(w);
    if target == 0 || target >= longer {
        return (z.clone(), 1.0);
    }
    let s = longer as f64 / target as f64;
    let nx = ((w as f64 / s) + 1e-9).floor().max(1.0) as usize;
    let ny = ((h as f64 / s) + 1e-9).floor().max(1.0) as usize;
    let wx = box_weights(nx, s);
    let wy = box_weights(ny, s);
    // Along x first (rows stay), then along y; separable, O(pixels · (s + 1)).
    let mut tmp = Array2::<f64>::zeros((h, nx));
    for y in 0..h {
        let row = z.row(y);
        for (i, ws) in wx.iter().enumerate() {
            tmp[[y, i]] = ws.iter().map(|&(j, wt)| row[j] as f64 * wt).sum();
        }
    }
    let mut out = Array2::<f32>::zeros((ny, nx));
    for (k, ws) in wy.iter().enumerate() {
        for i in 0..nx {
            out[[k, i]] = ws.iter().map(|&(j, wt)| tmp[[j, i]] * wt).sum::<f64>() as f32;
        }
    }
    (out, s)
}

/// Minimum, maximum and mean (f64) of the heights; `None` for an empty field.
pub fn min_max_mean(z: &Array2<f32>) -> Option<(f64, f64, f64)> {
    if z.is_empty() {
        return None;
    }
    let (mut lo, mut hi, mut sum) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &v in z {
        let v = v as f64;
        lo = lo.min(v);
        hi = hi.max(v);
        sum += v;
    }
    Some((lo, hi, sum / z.len() as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levelling_a_plane_gives_zeros_and_recovers_its_coefficients() {
        let mut z = Array2::from_shape_fn((7, 11), |(y, x)| {
            (3.5 + 0.25 * x as f64 - 1.5 * y as f64) as f32
        });
        let (a, b, c) = level_plane(&mut z);
        assert!((a - 3.5).abs() < 1e-5 && (b - 0.25).abs() < 1e-6 && (c + 1.5).abs() < 1e-6);
        assert!(z.iter().all(|v| v.abs() < 1e-5), "{z:?}");
    }

    #[test]
    fn levelling_matches_a_brute_force_least_squares_fit() {
        // Independent reference: solve the 3x3 normal equations by Cramer's rule.
        let z0 = Array2::from_shape_fn((5, 6), |(y, x)| ((x * x + 3 * y + x * y) % 7) as f32);
        let mut m = [[0.0f64; 3]; 3];
        let mut r = [0.0f64; 3];
        for ((y, x), &v) in z0.indexed_iter() {
            let f = [1.0, x as f64, y as f64];
            for i in 0..3 {
                r[i] += f[i] * v as f64;
                for j in 0..3 {
                    m[i][j] += f[i] * f[j];
                }
            }
        }
        let det = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det(&m);
        let coef: Vec<f64> = (0..3)
            .map(|k| {
                let mut mk = m;
                for i in 0..3 {
                    mk[i][k] = r[i];
                }
                det(&mk) / d
            })
            .collect();
        let mut z = z0.clone();
        let (a, b, c) = level_plane(&mut z);
        assert!(
            (a - coef[0]).abs() < 1e-9 && (b - coef[1]).abs() < 1e-9 && (c - coef[2]).abs() < 1e-9
        );
        for ((y, x), &v) in z.indexed_iter() {
            let expect = z0[[y, x]] as f64 - (coef[0] + coef[1] * x as f64 + coef[2] * y as f64);
            assert!((v as f64 - expect).abs() < 1e-5);
        }
    }

    #[test]
    fn block_mean_by_an_integer_factor_is_the_block_average() {
        let z = Array2::from_shape_fn((6, 8), |(y, x)| (x * 10 + y) as f32);
        let (r, s) = resample_block_mean(&z, 4);
        assert_eq!((r.dim(), s), ((3, 4), 2.0));
        // Block (0,0): x in {0,1}, y in {0,1} -> values 0,10,1,11 -> 5.5.
        assert_eq!(r[[0, 0]], 5.5);
        assert_eq!(r[[2, 3]], ((60 + 70) * 2 + 4 + 5 + 4 + 5) as f32 / 4.0);
        let (m0, m1) = (min_max_mean(&z).unwrap().2, min_max_mean(&r).unwrap().2);
        assert!((m0 - m1).abs() < 1e-9);
    }

    #[test]
    fn fractional_block_mean_preserves_the_mean_of_the_covered_region() {
        let z = Array2::from_shape_fn((30, 45), |(y, x)| (((x * 31 + y * 17) % 23) as f32).sqrt());
        let (r, s) = resample_block_mean(&z, 20);
        assert!((s - 2.25).abs() < 1e-12);
        assert_eq!(r.dim(), (13, 20)); // floor(30 / 2.25) = 13 rows
                                       // Brute force: mean over the covered rows 0..29.25, i.e. rows 0..28 fully + row 29 at 1/4.
        let covered: f64 = z
            .indexed_iter()
            .map(|((y, _), &v)| v as f64 * if y < 29 { 1.0 } else { 0.25 })
            .sum::<f64>()
            / (29.25 * 45.0);
        assert!((min_max_mean(&r).unwrap().2 - covered).abs() < 1e-5);
        // Divisible sizes: the whole mean.
        let z = Array2::from_shape_fn((27, 36), |(y, x)| ((x * y) % 11) as f32);
        let (r, s) = resample_block_mean(&z, 16);
        assert_eq!((r.dim(), s), ((12, 16), 2.25));
        assert!((min_max_mean(&r).unwrap().2 - min_max_mean(&z).unwrap().2).abs() < 1e-5);
        let (same, one) = resample_block_mean(&z, 100);
        assert_eq!((same, one), (z, 1.0));
    }
}
