//! Synthetic carbide micrographs with a known answer: a textured matrix with bright carbide
//! particles of log-normal sizes, round and elongated, covering a requested area fraction exactly
//! (in the noiseless image), then blurred and given shot noise like an SEM image.
//!
//! Particles are ellipses of the area of a circle with a log-normal diameter, placed at random
//! without touching one another (so each is one 8-connected particle), pixel by pixel in raster
//! order until the phase holds exactly `round(fraction * pixels)` pixels: the last particle may be
//! cut short.

use crate::synth::try_fbm_surface;
use crate::ImageError;
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal, Normal};

/// Everything that defines a synthetic carbide micrograph.
#[derive(Debug, Clone, PartialEq)]
pub struct CarbideSpec {
    /// Rows, pixels.
    pub rows: usize,
    /// Columns, pixels.
    pub cols: usize,
    /// Area fraction of the carbides, in [0, 0.6].
    pub fraction: f64,
    /// Median equivalent diameter of the particles, pixels.
    pub median_diameter_px: f64,
    /// Log-normal shape (standard deviation of ln diameter).
    pub sigma: f64,
    /// Share of elongated particles (aspect ratio 2-4); the others are round.
    pub elongated: f64,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
    /// Standard deviation of the Gaussian blur, pixels (0: none).
    pub blur_px: f64,
    /// Shot noise: standard deviation at full scale, as a share of full scale (0: none); it
    /// grows with the square root of the signal.
    pub noise: f64,
}

impl Default for CarbideSpec {
    fn default() -> Self {
        CarbideSpec {
            rows: 384,
            cols: 512,
            fraction: 0.2,
            median_diameter_px: 9.0,
            sigma: 0.4,
            elongated: 0.3,
            seed: 1,
            blur_px: 0.8,
            noise: 0.03,
        }
    }
}

/// What is true of a generated image.
#[derive(Debug, Clone, PartialEq)]
pub struct CarbideTruth {
    /// Carbide pixels / all pixels of the noiseless image.
    pub area_fraction: f64,
    /// Particles placed (each one 8-connected particle).
    pub particles: usize,
    /// Of which touching the image border.
    pub touching_border: usize,
}

fn bad(detail: String) -> ImageError {
    ImageError::Encode {
        path: "<synthetic carbide micrograph>".into(),
        detail,
    }
}

/// The carbide mask and its truth.
pub fn carbide_mask(spec: &CarbideSpec) -> Result<(Array2<bool>, CarbideTruth), ImageError> {
    let (h, w) = (spec.rows, spec.cols);
    if h < 2 || w < 2 || !(0.0..=0.6).contains(&spec.fraction) {
        return Err(bad(format!(
            "{w}x{h} pixels with fraction {}: needs at least 2x2 and a fraction in [0, 0.6]",
            spec.fraction
        )));
    }
    let target = (spec.fraction * (h * w) as f64).round() as usize;
    let diameter = LogNormal::new(spec.median_diameter_px.max(1.0).ln(), spec.sigma.max(0.0))
        .map_err(|e| bad(e.to_string()))?;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut mask = Array2::from_elem((h, w), false);
    let (mut count, mut placed, mut border, mut misses) = (0usize, 0usize, 0usize, 0usize);
    while count < target {
        let d: f64 = diameter.sample(&mut rng);
        let aspect = if rng.gen::<f64>() < spec.elongated {
            rng.gen_range(2.0..4.0)
        } else {
            1.0
        };
        let (a, b) = (0.5 * d * f64::sqrt(aspect), 0.5 * d / f64::sqrt(aspect));
        let theta: f64 = rng.gen_range(0.0..std::f64::consts::PI);
        let (cy, cx) = (rng.gen_range(0.0..h as f64), rng.gen_range(0.0..w as f64));
        let (s, c) = theta.sin_cos();
        let r = a.ceil() as i64 + 1;
        let inside = |y: i64, x: i64| {
            let (dy, dx) = (y as f64 - cy, x as f64 - cx);
            let (u, v) = (dx * c + dy * s, -dx * s + dy * c);
            (u / a).powi(2) + (v / b).powi(2) <= 1.0
        };
        let (y0, y1) = ((cy as i64 - r).max(0), (cy as i64 + r).min(h as i64 - 1));
        let (x0, x1) = ((cx as i64 - r).max(0), (cx as i64 + r).min(w as i64 - 1));
        let mut pixels = Vec::new();
        let mut clear = true;
        'scan: for y in y0..=y1 {
            for x in x0..=x1 {
                if !inside(y, x) {
                    continue;
                }
                // No pixel of another particle within the 8-neighbourhood.
                for ny in (y - 1).max(0)..=(y + 1).min(h as i64 - 1) {
                    for nx in (x - 1).max(0)..=(x + 1).min(w as i64 - 1) {
                        if mask[[ny as usize, nx as usize]] {
                            clear = false;
                            break 'scan;
                        }
                    }
                }
                pixels.push((y as usize, x as usize));
            }
        }
        if !clear || pixels.is_empty() {
            misses += 1;
            if misses > 200_000 {
                return Err(bad(format!(
                    "cannot place more particles at fraction {} (reached {:.4})",
                    spec.fraction,
                    count as f64 / (h * w) as f64
                )));
            }
            continue;
        }
        let mut touches = false;
        for (y, x) in pixels {
            if count == target {
                break;
            }
            mask[[y, x]] = true;
            count += 1;
            touches |= y == 0 || x == 0 || y + 1 == h || x + 1 == w;
        }
        placed += 1;
        border += usize::from(touches);
    }
    Ok((
        mask,
        CarbideTruth {
            area_fraction: count as f64 / (h * w) as f64,
            particles: placed,
            touching_border: border,
        },
    ))
}

/// The grey levels (0..=65535 for 16 bits, 0..=255 for 8) of a carbide micrograph: matrix around
/// 30 % of full scale with an fBm texture of +-8 %, carbides at 80 %, blurred, with shot noise.
pub fn carbide_grey(
    spec: &CarbideSpec,
    sixteen_bit: bool,
) -> Result<(Array2<u16>, CarbideTruth), ImageError> {
    let (mask, truth) = carbide_mask(spec)?;
    let texture = try_fbm_surface(spec.rows, spec.cols, 0.6, spec.seed ^ 0x5eed)
        .map_err(|e| bad(e.to_string()))?;
    let (lo, hi) = texture
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v as f64), b.max(v as f64))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    let ideal = Array2::from_shape_fn(mask.dim(), |(y, x)| {
        let t = (texture[[y, x]] as f64 - lo) / span - 0.5;
        if mask[[y, x]] {
            0.80 + 0.02 * t
        } else {
            0.30 + 0.16 * t
        }
    });
    let blurred = gaussian_blur(&ideal, spec.blur_px);
    let full = if sixteen_bit { 65535.0 } else { 255.0 };
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed.wrapping_add(0x9e37_79b9));
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    let grey = blurred.mapv(|v| {
        let noisy = v + spec.noise * v.max(0.0).sqrt() * normal.sample(&mut rng);
        (noisy.clamp(0.0, 1.0) * full).round() as u16
    });
    Ok((grey, truth))
}

/// A carbide micrograph as an uncompressed grey TIFF (8 or 16 bit) as an FEI instrument writes
/// it: the scanned area, an FEI-like databar below it (`max(rows / 8, 8)` rows) and FEI INI
/// metadata (tag 34682: `[Image] ResolutionY` = the scanned rows, so `crop auto` removes the bar;
/// `[Scan] PixelWidth` and the resolution tags = `pixel_size_m` when given; 15 kV, 10 mm), and its
/// truth (of the scanned area).
pub fn carbide_tiff(
    spec: &CarbideSpec,
    bits: crate::micrograph::BitDepth,
    pixel_size_m: Option<f64>,
) -> Result<(Vec<u8>, CarbideTruth), ImageError> {
    use crate::micrograph::{
        draw_databar, fei_metadata, grey_tiff_bytes_tagged, BitDepth, DatabarStyle,
    };
    let sixteen = bits == BitDepth::Sixteen;
    let (grey, truth) = carbide_grey(spec, sixteen)?;
    let bar = (spec.rows / 8).max(8);
    let mut written = Array2::zeros((spec.rows + bar, spec.cols));
    written
        .slice_mut(ndarray::s![..spec.rows, ..])
        .assign(&grey);
    let full = if sixteen { u16::MAX } else { 255 };
    draw_databar(&mut written, spec.rows, DatabarStyle::FeiBand, full);
    let meta = fei_metadata(spec.cols, spec.rows, pixel_size_m, 15_000.0, 0.01);
    let tags = [(crate::tiffmeta::TAG_FEI_HELIOS, meta.as_str())];
    Ok((
        grey_tiff_bytes_tagged(&written, bits, pixel_size_m, &tags)?,
        truth,
    ))
}

impl CarbideTruth {
    /// The truth as a CSV row `file,area_fraction,particles,touching_border` (with its header).
    pub fn csv(&self, file: &str) -> String {
        format!(
            "file,area_fraction,particles,touching_border\n{file},{},{},{}\n",
            self.area_fraction, self.particles, self.touching_border
        )
    }
}

/// Separable Gaussian blur (kernel radius 3 sigma, edges clamped).
fn gaussian_blur(z: &Array2<f64>, sigma: f64) -> Array2<f64> {
    if sigma <= 0.0 {
        return z.clone();
    }
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let norm: f64 = k.iter().sum();
    let (h, w) = z.dim();
    let pass = |src: &Array2<f64>, along_x: bool| {
        Array2::from_shape_fn((h, w), |(y, x)| {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let o = j as i64 - r;
                let (yy, xx) = if along_x {
                    (y, (x as i64 + o).clamp(0, w as i64 - 1) as usize)
                } else {
                    ((y as i64 + o).clamp(0, h as i64 - 1) as usize, x)
                };
                acc += kv * src[[yy, xx]];
            }
            acc / norm
        })
    };
    pass(&pass(z, true), false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noiseless_mask_holds_the_requested_fraction_exactly() {
        for (fraction, seed) in [(0.05, 1), (0.2, 2), (0.4, 3), (0.0, 4)] {
            let spec = CarbideSpec {
                rows: 120,
                cols: 160,
                fraction,
                seed,
                ..Default::default()
            };
            let (mask, truth) = carbide_mask(&spec).unwrap();
            let count = mask.iter().filter(|&&m| m).count();
            assert_eq!(
                count,
                (fraction * 19200.0_f64).round() as usize,
                "{fraction}"
            );
            assert_eq!(truth.area_fraction, count as f64 / 19200.0);
            assert!(fraction == 0.0 || truth.particles > 0);
            // Deterministic for a seed.
            assert_eq!(carbide_mask(&spec).unwrap().0, mask);
        }
        assert!(carbide_mask(&CarbideSpec {
            fraction: 0.9,
            ..Default::default()
        })
        .is_err());
    }

    #[test]
    fn grey_levels_separate_the_phases_before_noise() {
        let spec = CarbideSpec {
            rows: 60,
            cols: 80,
            blur_px: 0.0,
            noise: 0.0,
            ..Default::default()
        };
        let (grey, truth) = carbide_grey(&spec, false).unwrap();
        let (mask, _) = carbide_mask(&spec).unwrap();
        // Matrix at most 0.38 of 255, carbides at least 0.79.
        for (g, m) in grey.iter().zip(mask.iter()) {
            assert!(if *m { *g >= 201 } else { *g <= 97 }, "{g} {m}");
        }
        let bright = grey.iter().filter(|&&g| g > 150).count();
        assert_eq!(bright as f64 / 4800.0, truth.area_fraction);
    }
}
