//! Exact comparisons of weighted sums of heights.
//!
//! Every visibility test in this crate has the form `h0 w0 + h1 w1 >= a wa + b wb`, where the `h`,
//! `a`, `b` are heights (or series values) and the `w` are non-negative integers, at most the span of
//! the pair in pixels (or time steps): the interpolation weights and `t` multiplied by their common
//! denominator. Two strategies decide it exactly:
//!
//! - [`Plain`]: plain f64 arithmetic. It is exact when every value is an integer multiple of a common
//!   power of two `2^e` and `max |value| / 2^e * 2 * max_weight < 2^53`: then every product and sum
//!   is an integer multiple of `2^e` below `2^(53 + e)` in magnitude, hence representable, so no
//!   operation rounds. [`plain_is_exact`] checks this for a data set. It holds for every 8- and
//!   16-bit micrograph (integers below 2^16, spans below 2^20) and for f32 fields whose values span
//!   fewer than about 2^(53 - 24) binades less the span bits.
//! - [`Robust`]: for anything else (e.g. levelled f32 fields with values near zero, arbitrary f64
//!   series). A floating-point filter with a proven error bound decides the clear cases; the rest are
//!   decided by exact expansion arithmetic (error-free two-product and two-sum, Shewchuk 1997), whose
//!   sign is exact for finite values of magnitude in [2^-900, 2^900] (or zero).

/// A strategy deciding `h0 w0 + h1 w1 >= a wa + b wb` exactly (weights are integers as f64).
pub(crate) trait Cmp: Copy + Send + Sync + 'static {
    /// Whether `h0 w0 + h1 w1 >= a wa + b wb`, decided exactly.
    #[allow(clippy::too_many_arguments)]
    fn ge(h0: f64, w0: f64, h1: f64, w1: f64, a: f64, wa: f64, b: f64, wb: f64) -> bool;
}

/// Plain f64 arithmetic; exact only under [`plain_is_exact`].
#[derive(Clone, Copy)]
pub(crate) struct Plain;

impl Cmp for Plain {
    #[inline(always)]
    fn ge(h0: f64, w0: f64, h1: f64, w1: f64, a: f64, wa: f64, b: f64, wb: f64) -> bool {
        h0 * w0 + h1 * w1 >= a * wa + b * wb
    }
}

/// Filtered exact arithmetic, valid for all finite values in the documented range.
#[derive(Clone, Copy)]
pub(crate) struct Robust;

impl Cmp for Robust {
    #[inline]
    fn ge(h0: f64, w0: f64, h1: f64, w1: f64, a: f64, wa: f64, b: f64, wb: f64) -> bool {
        let (p0, p1, p2, p3) = (h0 * w0, h1 * w1, a * wa, b * wb);
        let s = (p0 + p1) - (p2 + p3);
        // Each product and each of the three sums rounds by at most 2^-53 relative; the total error is
        // below 4 * 2^-53 * (|p0| + |p1| + |p2| + |p3|) (with slack for the error of the bound).
        let bound = 8.0 * f64::EPSILON * (p0.abs() + p1.abs() + p2.abs() + p3.abs());
        if s > bound {
            return true;
        }
        if s < -bound {
            return false;
        }
        exact_sign([(h0, w0), (h1, w1), (-a, wa), (-b, wb)]) >= 0
    }
}

/// `(s, e)` with `s = fl(a + b)` and `a + b = s + e` exactly (Knuth's two-sum).
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bv = s - a;
    let av = s - bv;
    (s, (a - av) + (b - bv))
}

/// `(p, e)` with `p = fl(a b)` and `a b = p + e` exactly (needs no underflow).
#[inline]
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// The exact sign (-1, 0, 1) of `sum x_i y_i`.
pub(crate) fn exact_sign<const N: usize>(terms: [(f64, f64); N]) -> i32 {
    // Expansion: non-overlapping components in increasing magnitude (Shewchuk's grow-expansion); its
    // sign is the sign of its largest non-zero component.
    let mut e: Vec<f64> = Vec::with_capacity(2 * N + 1);
    for (x, y) in terms {
        let (p, err) = two_product(x, y);
        for v in [err, p] {
            let mut q = v;
            for c in e.iter_mut() {
                let (s, h) = two_sum(q, *c);
                *c = h;
                q = s;
            }
            e.push(q);
        }
    }
    match e.iter().rev().find(|&&c| c != 0.0) {
        Some(&c) if c > 0.0 => 1,
        Some(_) => -1,
        None => 0,
    }
}

/// Whether [`Plain`] arithmetic is exact for `values` with integer weights up to `max_weight`
/// (see the module docs for the argument).
pub(crate) fn plain_is_exact(values: impl Iterator<Item = f64>, max_weight: u64) -> bool {
    let mut lowest = i64::MAX; // exponent of the lowest set bit over all non-zero values
    let mut highest = i64::MIN; // exponent of the highest set bit
    for v in values {
        if v == 0.0 {
            continue;
        }
        let bits = v.abs().to_bits();
        let biased = ((bits >> 52) & 0x7ff) as i64;
        let frac = bits & ((1u64 << 52) - 1);
        let (mant, exp) = if biased == 0 {
            (frac, -1074)
        } else {
            (frac | (1u64 << 52), biased - 1075)
        };
        lowest = lowest.min(exp + mant.trailing_zeros() as i64);
        highest = highest.max(exp + 63 - mant.leading_zeros() as i64);
    }
    if lowest == i64::MAX {
        return true; // all zero
    }
    let value_bits = highest - lowest + 1; // max |v| / 2^lowest < 2^value_bits
    let weight_bits = 64 - (2 * max_weight.max(1)).leading_zeros() as i64; // 2 max_weight < 2^weight_bits
    value_bits + weight_bits <= 53
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_sign_sees_what_rounding_hides() {
        // 1e17 + 1 - 1e17 - 1 = 0 exactly; naive f64 gives -1.
        assert_eq!(
            exact_sign([(1e17, 1.0), (1.0, 1.0), (-1e17, 1.0), (-1.0, 1.0)]),
            0
        );
        assert_eq!(
            exact_sign([(1e17, 1.0), (2.0, 1.0), (-1e17, 1.0), (-1.0, 1.0)]),
            1
        );
        // The double 0.1 times 3 is 0.30000000000000001665..., above the double 0.29999999999999998889...
        assert_eq!(exact_sign([(0.1, 3.0), (-0.3, 1.0)]), 1);
        assert!(Robust::ge(0.1, 3.0, 0.0, 0.0, 0.3, 1.0, 0.0, 0.0));
        assert!(!Robust::ge(1e-30, 1.0, 0.0, 0.0, 1e-30, 1.0, 1e-300, 1.0));
        assert!(Robust::ge(1e20, 1.0, 1.0, 1.0, 1e20, 1.0, 1.0, 1.0));
    }

    #[test]
    fn plain_exactness_check() {
        assert!(plain_is_exact([0.0, 255.0, 3.0].into_iter(), 1 << 20));
        assert!(plain_is_exact([0.5, 65535.0].into_iter(), 1 << 12));
        assert!(!plain_is_exact([1e-8, 100.0].into_iter(), 1280));
        assert!(!plain_is_exact([0.1f32 as f64].into_iter(), 1 << 30));
    }
}
