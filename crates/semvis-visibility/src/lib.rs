//! Stage 2 of semvis: visibility networks of series and height fields.

/// Whether points `i < j` of the series `y` (at times `i` and `j`) see each other by the natural
/// visibility criterion of Lacasa et al. (2008): every `k` strictly between has
/// `y_k < y_j + (y_i - y_j)(j - k)/(j - i)`. Decided exactly by multiplying through by `j - i`.
///
/// This is the direct O(j - i) test, used as a reference for the fast algorithms.
pub fn naturally_visible(y: &[f64], i: usize, j: usize) -> bool {
    assert!(i < j && j < y.len(), "need i < j < len");
    let span = (j - i) as f64;
    (i + 1..j).all(|k| y[k] * span < y[j] * span + (y[i] - y[j]) * (j - k) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_worked_series() {
        // 3 1 2: 0 sees 2 over the valley; 1 2 3 collinear: the middle point blocks.
        assert!(naturally_visible(&[3.0, 1.0, 2.0], 0, 2));
        assert!(!naturally_visible(&[1.0, 2.0, 3.0], 0, 2));
        assert!(naturally_visible(&[1.0, 5.0], 0, 1));
    }
}
