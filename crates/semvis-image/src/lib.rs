//! Stage 1 of semvis: SEM micrographs to calibrated height fields.
//!
//! A micrograph's grey level is read as height (the article's "colour depth"); the result is a
//! [`HeightField`], the input of every later stage.

use ndarray::Array2;

pub mod synth;

/// Heights on a regular grid, row = y, column = x, with the physical size of one pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightField {
    /// Heights in grey levels (or the unit of the source array), `heights[[y, x]]`.
    pub heights: Array2<f32>,
    /// Edge length of one pixel in metres; `None` when the image is uncalibrated.
    pub pixel_size_m: Option<f64>,
}

impl HeightField {
    /// Wraps an array of heights; the pixel size is unknown until calibrated.
    pub fn new(heights: Array2<f32>) -> Self {
        HeightField {
            heights,
            pixel_size_m: None,
        }
    }

    /// Number of columns (pixels along x).
    pub fn width(&self) -> usize {
        self.heights.ncols()
    }

    /// Number of rows (pixels along y).
    pub fn height(&self) -> usize {
        self.heights.nrows()
    }

    /// Mean height, accumulated in f64; `None` for an empty field.
    pub fn mean(&self) -> Option<f64> {
        let n = self.heights.len();
        (n > 0).then(|| self.heights.iter().map(|&z| z as f64).sum::<f64>() / n as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_and_mean() {
        let f = HeightField::new(Array2::from_shape_fn((2, 3), |(y, x)| (y * 3 + x) as f32));
        assert_eq!((f.width(), f.height()), (3, 2));
        assert_eq!(f.mean(), Some(2.5));
        assert_eq!(HeightField::new(Array2::zeros((0, 0))).mean(), None);
    }
}
