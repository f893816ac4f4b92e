//! Grey-level thresholds: Otsu's (two classes) and multi-level Otsu (three or more), on a 256-bin
//! histogram between the image's minimum and maximum. One home for the box counting of
//! semvis-fractal and the phase analysis of semvis-measures.
//!
//! A threshold is the largest grey level of the darker class, so `z > t` is exactly the brighter
//! class. Ties in the between-class variance go to the first (darkest) split.
//!
//! The class means are those of the pixels' own grey levels (each bin keeps the sum of its
//! values), not of bin indices: an 8-bit image spanning fewer than 256 levels puts its levels on
//! bins that are not evenly spaced, and index means would move the split (by 2 levels and 3.3
//! points of area fraction on the shared Zeiss 512 micrograph, against Otsu over the grey values
//! themselves, which scikit-image computes on the uint8 array). For integer images of at most 256
//! levels the criterion is then exactly Otsu's over the grey values.

use ndarray::Array2;

/// Bins of the histogram.
pub const BINS: usize = 256;

/// Why a threshold cannot be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThresholdError {
    /// Every pixel has the same grey level.
    #[error("the image is constant ({value}): it has no threshold")]
    Constant {
        /// The grey level.
        value: f64,
    },
    /// Fewer than two classes, or more than the histogram can separate.
    #[error("{classes} classes: multi-level Otsu separates 2 to 5")]
    Classes {
        /// Classes asked for.
        classes: usize,
    },
    /// A grey level is not finite.
    #[error("the image holds a non-finite grey level")]
    NonFinite,
}

/// The 256-bin histogram of an image with the sum and the largest of the values in each bin.
struct Histogram {
    counts: [f64; BINS],
    sums: [f64; BINS],
    top: [f64; BINS],
}

fn histogram(z: &Array2<f32>) -> Result<Histogram, ThresholdError> {
    // One pass for the range; a NaN or an infinity shows in it (NaN as an empty range).
    let (lo, hi) = z
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = (lo as f64, hi as f64);
    if !lo.is_finite() || !hi.is_finite() || z.iter().any(|v| v.is_nan()) {
        return Err(ThresholdError::NonFinite);
    }
    // Non-finite values were refused above, so lo >= hi means every value is the same.
    if lo >= hi {
        return Err(ThresholdError::Constant {
            value: if lo.is_finite() { lo } else { 0.0 },
        });
    }
    let bin = |v: f64| (((v - lo) / (hi - lo) * BINS as f64) as usize).min(BINS - 1);
    let mut h = Histogram {
        counts: [0.0; BINS],
        sums: [0.0; BINS],
        top: [f64::NEG_INFINITY; BINS],
    };
    for &v in z.iter() {
        let b = bin(v as f64);
        h.counts[b] += 1.0;
        // Relative to the minimum: the sums stay small and exact for integer levels.
        h.sums[b] += v as f64 - lo;
        h.top[b] = h.top[b].max(v as f64);
    }
    Ok(h)
}

impl Histogram {
    /// The largest grey level in bins `0..=last`.
    fn top_through(&self, last: usize) -> f64 {
        self.top[..=last]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Otsu's threshold: the split of the histogram maximising the between-class variance
/// `w0 w1 (mu0 - mu1)^2` (class means of the pixels' grey levels); the largest grey level of the
/// dark class.
pub fn otsu(z: &Array2<f32>) -> Result<f64, ThresholdError> {
    let h = histogram(z)?;
    let total: f64 = h.counts.iter().sum();
    let sum_all: f64 = h.sums.iter().sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let (mut best, mut best_t) = (-1.0, 0);
    for (t, &count) in h.counts.iter().enumerate().take(BINS - 1) {
        w0 += count;
        sum0 += h.sums[t];
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let d = sum0 / w0 - (sum_all - sum0) / w1;
        let between = w0 * w1 * d * d;
        if between > best {
            best = between;
            best_t = t;
        }
    }
    Ok(h.top_through(best_t))
}

/// Multi-level Otsu: the `classes - 1` thresholds that maximise the between-class variance
/// `sum_k w_k mu_k^2` over all splits of the histogram into `classes` runs of non-empty bins
/// (exhaustive over the bins, by dynamic programming); ascending. `classes` is 2 to 5.
pub fn multi_otsu(z: &Array2<f32>, classes: usize) -> Result<Vec<f64>, ThresholdError> {
    if !(2..=5).contains(&classes) {
        return Err(ThresholdError::Classes { classes });
    }
    let h = histogram(z)?;
    // Prefix sums of weight and of grey level: class (a..=b) in O(1).
    let mut w = [0.0; BINS + 1];
    let mut m = [0.0; BINS + 1];
    for i in 0..BINS {
        w[i + 1] = w[i] + h.counts[i];
        m[i + 1] = m[i] + h.sums[i];
    }
    // A class's share of the criterion; empty classes are not allowed.
    let score = |a: usize, b: usize| {
        let wt = w[b + 1] - w[a];
        if wt == 0.0 {
            f64::NEG_INFINITY
        } else {
            let mt = m[b + 1] - m[a];
            mt * mt / wt
        }
    };
    // best[k][b]: the best score of k + 1 classes covering bins 0..=b; cut[k][b]: last start.
    let mut best = vec![[f64::NEG_INFINITY; BINS]; classes];
    let mut cut = vec![[0usize; BINS]; classes];
    for (b, slot) in best[0].iter_mut().enumerate() {
        *slot = score(0, b);
    }
    for k in 1..classes {
        for b in k..BINS {
            for a in k..=b {
                let s = best[k - 1][a - 1] + score(a, b);
                if s > best[k][b] {
                    best[k][b] = s;
                    cut[k][b] = a;
                }
            }
        }
    }
    if best[classes - 1][BINS - 1] == f64::NEG_INFINITY {
        return Err(ThresholdError::Classes { classes });
    }
    let mut starts = Vec::with_capacity(classes - 1);
    let mut b = BINS - 1;
    for k in (1..classes).rev() {
        let a = cut[k][b];
        starts.push(a);
        b = a - 1;
    }
    starts.reverse();
    Ok(starts.iter().map(|&a| h.top_through(a - 1)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn otsu_of_a_bimodal_histogram_worked_by_hand() {
        // 6 pixels at 0, 2 at 10, 2 at 200, 6 at 255: grey 0..255 maps to bins 0..255 one to
        // one. Splits after 0, 10 or 200: between-class variance w0 w1 (mu0 - mu1)^2 / n^2 is
        // 6*10*(0-(20+400+1530)/10)^2 = 6*10*195^2 = 2,281,500 after 0;
        // 8*8*(2.5-(400+1530)/8)^2 = 64*238.75^2 = 3,648,100 after 10;
        // 10*6*(((20+400)/10)-255)^2 = 60*213^2 = 2,722,140 after 200: the split after 10 wins.
        let v = [[0.0f32; 6].as_slice(), &[10.0; 2], &[200.0; 2], &[255.0; 6]].concat();
        let z = Array2::from_shape_vec((4, 4), v).unwrap();
        assert_eq!(otsu(&z).unwrap(), 10.0);
        // Three classes: the middle class splits off.
        assert_eq!(multi_otsu(&z, 3).unwrap().len(), 2);
    }

    /// Otsu over the distinct grey levels themselves, by brute force (ties to the darkest).
    fn otsu_over_levels(v: &[f32]) -> f64 {
        let mut levels: Vec<f64> = v.iter().map(|&x| x as f64).collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        let n = v.len() as f64;
        let (mut best, mut best_t) = (-1.0, levels[0]);
        for &t in &levels[..levels.len() - 1] {
            let (dark, bright): (Vec<f64>, Vec<f64>) =
                v.iter().map(|&x| x as f64).partition(|&x| x <= t);
            let (w0, w1) = (dark.len() as f64 / n, bright.len() as f64 / n);
            let mu0 = dark.iter().sum::<f64>() / dark.len() as f64;
            let mu1 = bright.iter().sum::<f64>() / bright.len() as f64;
            let between = w0 * w1 * (mu0 - mu1).powi(2);
            if between > best * (1.0 + 1e-12) {
                (best, best_t) = (between, t);
            }
        }
        best_t
    }

    #[test]
    fn otsu_is_otsu_over_the_grey_levels_when_the_image_spans_few_of_them() {
        // 8-bit images spanning 20 to 251 levels: bins are narrower than a level and unevenly
        // filled, yet the split is the one over the levels themselves.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f64 / (1u64 << 31) as f64
        };
        for (case, span) in [20.0, 57.0, 120.0, 170.0, 200.0, 215.0, 229.0, 240.0, 251.0]
            .iter()
            .cycle()
            .take(36)
            .enumerate()
        {
            let v: Vec<f32> = (0..900)
                .map(|i| {
                    // Two skewed modes, squared so that the occupied levels are uneven.
                    let u = next();
                    let base = if i % 3 == 0 {
                        0.65 + 0.35 * u
                    } else {
                        0.5 * u * u
                    };
                    (30.0 + (base * span).round()) as f32
                })
                .collect();
            let z = Array2::from_shape_vec((30, 30), v.clone()).unwrap();
            assert_eq!(otsu(&z).unwrap(), otsu_over_levels(&v), "case {case}");
        }
    }

    #[test]
    fn three_separated_levels_are_split_between_them() {
        let v: Vec<f32> = (0..300)
            .map(|i| match i % 3 {
                0 => 10.0 + (i % 7) as f32,
                1 => 120.0 + (i % 5) as f32,
                _ => 240.0 + (i % 4) as f32,
            })
            .collect();
        let z = Array2::from_shape_vec((10, 30), v).unwrap();
        let t = multi_otsu(&z, 3).unwrap();
        assert_eq!(t, vec![16.0, 124.0]);
        let one = otsu(&z).unwrap();
        assert!(one == 16.0 || one == 124.0, "{one}");
    }

    #[test]
    fn constant_images_and_bad_class_counts_are_refused() {
        let z = Array2::from_elem((3, 3), 7.0f32);
        assert_eq!(otsu(&z), Err(ThresholdError::Constant { value: 7.0 }));
        let z = Array2::from_shape_vec((1, 2), vec![0.0f32, 1.0]).unwrap();
        assert_eq!(
            multi_otsu(&z, 1),
            Err(ThresholdError::Classes { classes: 1 })
        );
        // Two grey levels cannot make three non-empty classes.
        assert_eq!(
            multi_otsu(&z, 3),
            Err(ThresholdError::Classes { classes: 3 })
        );
        assert_eq!(otsu(&z).unwrap(), 0.0);
    }
}
