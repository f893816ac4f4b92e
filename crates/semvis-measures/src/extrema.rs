//! The article's "extreme number" of a micrograph.
//!
//! The article (Table 5) does not define it. semvis defines it as the number of strict local extrema
//! of the height field: interior pixels strictly higher (maxima) or strictly lower (minima) than all
//! 8 neighbours; border pixels and plateaus never count. Maxima and minima are reported apart; the
//! extreme number is their sum. These are the nodes of the visibility stage's `extrema` node set
//! (`semvis_visibility::nodes::strict_local_extrema`), so the count and the network agree.

use ndarray::Array2;
use semvis_image::HeightField;
use semvis_visibility::nodes::strict_local_extrema;

/// Strict local extrema of a height field, counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct ExtremeNumber {
    /// Strict local maxima (pixels).
    pub maxima: u64,
    /// Strict local minima (pixels).
    pub minima: u64,
    /// maxima + minima: the "extreme number".
    pub total: u64,
}

/// The extreme number of heights `z` (row = y, column = x).
pub fn extreme_number(z: &Array2<f32>) -> ExtremeNumber {
    let e = strict_local_extrema(z);
    let (maxima, minima) = (e.maxima.len() as u64, e.minima.len() as u64);
    ExtremeNumber {
        maxima,
        minima,
        total: maxima + minima,
    }
}

/// The extreme number of a height field.
pub fn extreme_number_of(field: &HeightField) -> ExtremeNumber {
    extreme_number(&field.heights)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn hand_worked_extrema() {
        // One peak at (1,1), one pit at (1,3); (1,2) is between them, so neither.
        let z = array![
            [5.0f32, 5.0, 5.0, 5.0, 5.0],
            [5.0, 9.0, 5.5, 1.0, 5.0],
            [5.0, 5.0, 5.0, 5.0, 5.0],
        ];
        assert_eq!(
            extreme_number(&z),
            ExtremeNumber {
                maxima: 1,
                minima: 1,
                total: 2
            }
        );
        // A plateau of two equal tops is not a strict maximum; border pixels never count.
        let z = array![
            [9.0f32, 0.0, 0.0, 0.0],
            [0.0, 4.0, 4.0, 0.0],
            [0.0, 0.0, 0.0, 0.0]
        ];
        assert_eq!(extreme_number(&z).total, 0);
        let hf = HeightField::new(array![[0.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]);
        assert_eq!(extreme_number_of(&hf).maxima, 1);
    }
}
