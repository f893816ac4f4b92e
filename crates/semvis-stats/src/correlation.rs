//! Correlation coefficients of paired samples: Kendall's tau-b (with its p-value), Pearson's r and
//! Spearman's rho.
//!
//! With Kendall's tau-b between the article's x5 (density of the 3D visibility network, Table 3) and
//! the measured carbide content (Table 3 Y = Table 4 MD) we get 0.1313, the article's "experimental
//! data (0.131)"; between x5 and the NN predictions (Table 4) we get 0.0216, its "NN (0.021)". Tau-a
//! (no tie correction) gives 0.1299 for the first, which does not round to 0.131.

use crate::error::{check_pairs, StatsError};
use std::cmp::Ordering;

/// Kendall's rank correlation of a paired sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Kendall {
    /// Kendall's tau-b, in [-1, 1]: (C - D) / sqrt((n0 - n1)(n0 - n2)), with C and D the concordant
    /// and discordant pairs, n0 = n(n-1)/2 and n1, n2 the pairs tied in x and in y. It equals tau-a
    /// when there are no ties.
    pub tau: f64,
    /// Two-sided p-value of tau = 0, from the normal approximation of S = C - D with the
    /// tie-corrected variance (Kendall 1970; what scipy's `kendalltau(method="asymptotic")` gives).
    pub p_value: f64,
}

/// Total order for values already checked to be finite.
fn cmp_f64(a: &f64, b: &f64) -> Ordering {
    a.partial_cmp(b).expect("finite values are ordered")
}

/// Tie statistics of a sorted sequence: sums over tie groups of size t of t(t-1)/2,
/// t(t-1)(2t+5), t(t-1) and t(t-1)(t-2), each as f64 (exact below 2^53).
#[derive(Default)]
struct Ties {
    pairs: u64,
    v_sum: f64,
    t1: f64,
    t2: f64,
}

fn ties_of_sorted(sorted: impl Iterator<Item = f64>) -> Ties {
    let mut ties = Ties::default();
    let mut add = |t: u64| {
        let tf = t as f64;
        ties.pairs += t * (t - 1) / 2;
        ties.v_sum += tf * (tf - 1.0) * (2.0 * tf + 5.0);
        ties.t1 += tf * (tf - 1.0);
        ties.t2 += tf * (tf - 1.0) * (tf - 2.0);
    };
    let mut prev: Option<f64> = None;
    let mut run = 0u64;
    for v in sorted {
        if prev == Some(v) {
            run += 1;
        } else {
            if run > 1 {
                add(run);
            }
            run = 1;
            prev = Some(v);
        }
    }
    if run > 1 {
        add(run);
    }
    ties
}

/// Sorts `v` by merge sort and returns the number of inversions (pairs i < j with v[i] > v[j]).
fn count_inversions(v: &mut [f64], buf: &mut [f64]) -> u64 {
    let n = v.len();
    if n < 2 {
        return 0;
    }
    let mid = n / 2;
    let (left_buf, right_buf) = buf.split_at_mut(mid);
    let mut swaps =
        count_inversions(&mut v[..mid], left_buf) + count_inversions(&mut v[mid..], right_buf);
    let (mut i, mut j, mut k) = (0, mid, 0);
    while i < mid && j < n {
        // Equal values are not inversions: take from the left first (stable).
        if v[j] < v[i] {
            buf[k] = v[j];
            swaps += (mid - i) as u64;
            j += 1;
        } else {
            buf[k] = v[i];
            i += 1;
        }
        k += 1;
    }
    buf[k..k + mid - i].copy_from_slice(&v[i..mid]);
    k += mid - i;
    buf[k..k + n - j].copy_from_slice(&v[j..n]);
    v.copy_from_slice(&buf[..n]);
    swaps
}

/// Kendall's tau-b of a paired sample and its two-sided p-value, in O(n log n) (Knight 1966).
///
/// Errors on fewer than two pairs, unequal lengths, non-finite values, or a constant sample (tau-b
/// is then 0/0).
pub fn kendall_tau(x: &[f64], y: &[f64]) -> Result<Kendall, StatsError> {
    check_pairs(x, y)?;
    let n = x.len();
    if n < 2 {
        return Err(StatsError::TooFew {
            statistic: "Kendall's tau",
            needed: 2,
            got: n,
        });
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| cmp_f64(&x[a], &x[b]).then(cmp_f64(&y[a], &y[b])));
    let x_ties = ties_of_sorted(order.iter().map(|&i| x[i]));
    // Pairs tied in both x and y: runs of equal (x, y) in the lexicographic order.
    let mut joint = 0u64;
    let mut run = 1u64;
    for w in order.windows(2) {
        if x[w[0]] == x[w[1]] && y[w[0]] == y[w[1]] {
            run += 1;
        } else {
            joint += run * (run - 1) / 2;
            run = 1;
        }
    }
    joint += run * (run - 1) / 2;
    // In (x, y) order, pairs tied in x are never inverted in y, so the inversions are the
    // discordant pairs.
    let mut ys: Vec<f64> = order.iter().map(|&i| y[i]).collect();
    let mut buf = vec![0.0; n];
    let discordant = count_inversions(&mut ys, &mut buf);
    let y_ties = ties_of_sorted(ys.iter().copied());

    let n0 = (n as u64) * (n as u64 - 1) / 2;
    if x_ties.pairs == n0 {
        return Err(StatsError::Constant { which: "x" });
    }
    if y_ties.pairs == n0 {
        return Err(StatsError::Constant { which: "y" });
    }
    let concordant = n0 - x_ties.pairs - y_ties.pairs + joint - discordant;
    let s = concordant as f64 - discordant as f64;
    let tau = s / (((n0 - x_ties.pairs) as f64) * ((n0 - y_ties.pairs) as f64)).sqrt();

    let nf = n as f64;
    let mut var = (nf * (nf - 1.0) * (2.0 * nf + 5.0) - x_ties.v_sum - y_ties.v_sum) / 18.0
        + x_ties.t1 * y_ties.t1 / (2.0 * nf * (nf - 1.0));
    if n > 2 {
        var += x_ties.t2 * y_ties.t2 / (9.0 * nf * (nf - 1.0) * (nf - 2.0));
    }
    let p_value = if var > 0.0 {
        let z = s.abs() / var.sqrt();
        statrs::function::erf::erfc(z / std::f64::consts::SQRT_2).min(1.0)
    } else {
        1.0
    };
    Ok(Kendall {
        tau: tau.clamp(-1.0, 1.0),
        p_value,
    })
}

/// Pearson's product-moment correlation r, in [-1, 1]. Errors on fewer than two pairs, unequal
/// lengths, non-finite values or a constant sample.
pub fn pearson(x: &[f64], y: &[f64]) -> Result<f64, StatsError> {
    check_pairs(x, y)?;
    let n = x.len();
    if n < 2 {
        return Err(StatsError::TooFew {
            statistic: "Pearson's r",
            needed: 2,
            got: n,
        });
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        let (dx, dy) = (a - mx, b - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    // A sample is constant when all values equal (the centred sum may be a rounding residue).
    if x.iter().all(|&v| v == x[0]) || sxx == 0.0 {
        return Err(StatsError::Constant { which: "x" });
    }
    if y.iter().all(|&v| v == y[0]) || syy == 0.0 {
        return Err(StatsError::Constant { which: "y" });
    }
    let r = sxy / (sxx.sqrt() * syy.sqrt());
    if !(sxx.is_finite() && syy.is_finite() && sxy.is_finite() && r.is_finite()) {
        return Err(StatsError::Overflow {
            statistic: "Pearson's r",
        });
    }
    Ok(r.clamp(-1.0, 1.0))
}

/// Ranks 1..=n of a finite sample, ties given the mean of the ranks they span.
pub fn average_ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| cmp_f64(&values[a], &values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        // Ranks start+1 ..= end share their mean.
        let rank = (start + 1 + end) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        start = end;
    }
    ranks
}

/// Spearman's rank correlation rho: Pearson's r of the average ranks (exact with ties). Errors as
/// [`pearson`].
pub fn spearman(x: &[f64], y: &[f64]) -> Result<f64, StatsError> {
    check_pairs(x, y)?;
    pearson(&average_ranks(x), &average_ranks(y))
}

/// The three coefficients of one paired sample, as `semvis correlate` reports them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Correlations {
    /// Kendall's tau-b.
    pub kendall_tau: f64,
    /// Two-sided p-value of Kendall's tau (normal approximation, tie-corrected variance).
    pub kendall_p: f64,
    /// Pearson's r.
    pub pearson_r: f64,
    /// Spearman's rho (average ranks for ties).
    pub spearman_rho: f64,
}

/// Kendall's tau-b with its p-value, Pearson's r and Spearman's rho of a paired sample.
pub fn correlate(x: &[f64], y: &[f64]) -> Result<Correlations, StatsError> {
    let k = kendall_tau(x, y)?;
    Ok(Correlations {
        kendall_tau: k.tau,
        kendall_p: k.p_value,
        pearson_r: pearson(x, y)?,
        spearman_rho: spearman(x, y)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// O(n^2) tau-b straight from the definition.
    fn brute_tau_b(x: &[f64], y: &[f64]) -> f64 {
        let (mut c, mut d, mut tx, mut ty) = (0i64, 0i64, 0i64, 0i64);
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let (a, b) = (x[i] - x[j], y[i] - y[j]);
                if a == 0.0 {
                    tx += 1;
                }
                if b == 0.0 {
                    ty += 1;
                }
                if a * b > 0.0 {
                    c += 1;
                } else if a * b < 0.0 {
                    d += 1;
                }
            }
        }
        let n0 = (x.len() * (x.len() - 1) / 2) as i64;
        (c - d) as f64 / (((n0 - tx) * (n0 - ty)) as f64).sqrt()
    }

    #[test]
    fn kendall_hand_worked() {
        // x = 1..4, y = 1, 3, 2, 4: one discordant pair of six, tau = (5 - 1) / 6.
        let k = kendall_tau(&[1.0, 2.0, 3.0, 4.0], &[1.0, 3.0, 2.0, 4.0]).unwrap();
        assert!((k.tau - 4.0 / 6.0).abs() < 1e-15);
        // S = 4, var = 4*3*13/18 = 26/3, z = 4/sqrt(26/3) = 1.3587, p = 0.17423.
        assert!((k.p_value - 0.174_231).abs() < 1e-5, "{}", k.p_value);
        let rev = kendall_tau(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap();
        assert_eq!(rev.tau, -1.0);
        // Ties: x = 1,1,2,3, y = 1,2,2,3. C = 4, D = 0, one tie in x, one in y: 4/sqrt(5*5).
        let t = kendall_tau(&[1.0, 1.0, 2.0, 3.0], &[1.0, 2.0, 2.0, 3.0]).unwrap();
        assert!((t.tau - 0.8).abs() < 1e-15);
        // Tie-corrected variance: (4*3*13 - 2*1*9 - 2*1*9) / 18 + (2 * 2) / (2*4*3) = 41/6;
        // z = 4 / sqrt(41/6) = 1.530184, p = erfc(z / sqrt 2) = 0.125971.
        assert!((t.p_value - 0.125_971_16).abs() < 1e-7, "{}", t.p_value);
        let c = correlate(&[1.0, 2.0, 3.0, 4.0], &[1.0, 3.0, 2.0, 4.0]).unwrap();
        assert!((c.kendall_tau - 4.0 / 6.0).abs() < 1e-15);
        assert!((c.pearson_r - 0.8).abs() < 1e-15 && (c.spearman_rho - 0.8).abs() < 1e-15);
    }

    #[test]
    fn kendall_matches_brute_force_with_ties() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let n = rng.gen_range(2..40);
            let x: Vec<f64> = (0..n).map(|_| rng.gen_range(0..6) as f64).collect();
            let y: Vec<f64> = (0..n).map(|_| rng.gen_range(0..6) as f64).collect();
            match kendall_tau(&x, &y) {
                Ok(k) => {
                    let b = brute_tau_b(&x, &y);
                    assert!((k.tau - b).abs() < 1e-12, "{x:?} {y:?}: {} vs {b}", k.tau);
                    assert!((0.0..=1.0).contains(&k.p_value));
                }
                Err(StatsError::Constant { .. }) => {
                    assert!(x.iter().all(|&v| v == x[0]) || y.iter().all(|&v| v == y[0]));
                }
                Err(e) => panic!("{e}"),
            }
        }
    }

    #[test]
    fn pearson_and_spearman_hand_worked() {
        // y = 2x + 1: r = 1; y = -x: r = -1.
        assert!((pearson(&[1.0, 2.0, 3.0], &[3.0, 5.0, 7.0]).unwrap() - 1.0).abs() < 1e-15);
        assert!((pearson(&[1.0, 2.0, 3.0], &[-1.0, -2.0, -3.0]).unwrap() + 1.0).abs() < 1e-15);
        // x = 1,2,3,4, y = 1,3,2,4: sxy = 4, sxx = syy = 5, r = 0.8.
        assert!(
            (pearson(&[1.0, 2.0, 3.0, 4.0], &[1.0, 3.0, 2.0, 4.0]).unwrap() - 0.8).abs() < 1e-15
        );
        // Monotone but non-linear: rho = 1.
        assert!(
            (spearman(&[1.0, 2.0, 3.0, 4.0], &[1.0, 8.0, 27.0, 1000.0]).unwrap() - 1.0).abs()
                < 1e-15
        );
        assert_eq!(
            average_ranks(&[10.0, 20.0, 10.0, 5.0]),
            [2.5, 4.0, 2.5, 1.0]
        );
    }

    #[test]
    fn undefined_correlations_are_errors() {
        assert_eq!(
            pearson(&[1.0, 1.0], &[1.0, 2.0]),
            Err(StatsError::Constant { which: "x" })
        );
        assert_eq!(
            kendall_tau(&[1.0, 2.0], &[3.0, 3.0]),
            Err(StatsError::Constant { which: "y" })
        );
        assert!(matches!(
            kendall_tau(&[1.0], &[1.0]),
            Err(StatsError::TooFew { .. })
        ));
        assert_eq!(spearman(&[], &[]), Err(StatsError::Empty));
        assert!(matches!(
            pearson(&[1e300, -1e300], &[1.0, 2.0]),
            Err(StatsError::Overflow { .. })
        ));
        assert_eq!(
            pearson(&[1.0, 2.0], &[1.0]),
            Err(StatsError::LengthMismatch { x: 2, y: 1 })
        );
    }
}
