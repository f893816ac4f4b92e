//! Synthetic carbide micrographs with a known answer: a textured matrix with bright carbide
//! particles of log-normal sizes, round and elongated, covering a requested area fraction exactly
//! (in the noiseless image), then blurred and given shot noise like an SEM image.
//!
//! Particles are ellipses of the area of a circle with a log-normal diameter, placed at random
//! without touching one another (so each is one 8-connected particle), pixel by pixel in raster
//! order until the phase holds exactly `round(fraction * pixels)` pixels: the last particle may be
//! cut short.
//!
//! The artefacts of real SEM images of carbides can be added, each off by default (the models of
//! `../shared/notes/carbide-artefacts.md`): large particles placed first, clusters of touching
//! particles, bright secondary-electron rims at the edges with grey interiors and a halo, an
//! illumination gradient and vignetting after the beam blur, and shot noise last.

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
    /// Additive linear illumination ramp in a random direction, peak to peak, as a share of the
    /// phase contrast (0: none; the note's 0.4).
    pub gradient: f64,
    /// Vignetting: the signal times `1 - V (r / r_corner)^2` about the centre (0: none; 0.3).
    pub vignette: f64,
    /// Secondary-electron edge effects, 0-1: a bright rim inside the boundary (+0.3 R of the
    /// contrast, decaying over 1.5 px), interiors greying towards `1 - 0.6 R` of the contrast
    /// deep inside large particles (over 8 px), a halo outside (+0.45 R, over 1 px).
    pub edge_rims: f64,
    /// Share of placements that are clusters of 3-8 touching round particles (each impinging on
    /// an earlier one: centres [`CLUSTER_OVERLAP`] of the sum of their radii apart), each cluster
    /// one 8-connected particle, clusters kept apart (0: none).
    pub touching: f64,
    /// Large particles of 60-140 px equivalent diameter placed before the others (0: none).
    pub large: usize,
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
            gradient: 0.0,
            vignette: 0.0,
            edge_rims: 0.0,
            touching: 0.0,
            large: 0,
        }
    }
}

/// What is true of a generated image.
#[derive(Debug, Clone, PartialEq)]
pub struct CarbideTruth {
    /// Carbide pixels / all pixels of the noiseless image.
    pub area_fraction: f64,
    /// Particles placed (each one 8-connected particle; a cluster counts once).
    pub particles: usize,
    /// Of which touching the image border.
    pub touching_border: usize,
    /// The particles a split of touching ones should find: the particles placed, each cluster
    /// counted by its members that added at least half their own area to it.
    pub members: usize,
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
    // Artefacts draw from streams of their own, so the default images stay as they were.
    let mut cluster_rng = ChaCha8Rng::seed_from_u64(spec.seed ^ 0xc1_0057e2);
    let mut mask = Array2::from_elem((h, w), false);
    let (mut count, mut placed, mut border, mut misses, mut members) = (0, 0, 0, 0usize, 0);
    let mut large_left = spec.large;
    let mut pixels: Vec<(usize, usize)> = Vec::new();
    let mut shape = std::collections::BTreeSet::new();
    while count < target {
        let cluster =
            large_left == 0 && spec.touching > 0.0 && cluster_rng.gen::<f64>() < spec.touching;
        let size = if cluster {
            cluster_rng.gen_range(3..=8)
        } else {
            1
        };
        shape.clear();
        let mut contributing = 0;
        let mut centres: Vec<(f64, f64, f64)> = Vec::new();
        for k in 0..size {
            let mut d: f64 = diameter.sample(&mut rng);
            if large_left > 0 {
                d = cluster_rng.gen_range(60.0..140.0);
            }
            let mut aspect = if rng.gen::<f64>() < spec.elongated {
                rng.gen_range(2.0..4.0)
            } else {
                1.0
            };
            if cluster && k > 0 {
                // Round members of about the first's size, each impinging on one earlier member
                // and no nearer to any other: each keeps a core a split can find.
                aspect = 1.0;
                d = 2.0 * centres[0].2 * cluster_rng.gen_range(0.8..1.25);
            } else if cluster {
                // Beads of a few pixels have no neck to cut: clusters of particles at least the
                // median size.
                aspect = 1.0;
                d = d.max(spec.median_diameter_px);
            }
            let theta: f64 = rng.gen_range(0.0..std::f64::consts::PI);
            let (py, px) = if k == 0 {
                (rng.gen_range(0.0..h as f64), rng.gen_range(0.0..w as f64))
            } else {
                let mut spot = None;
                for _ in 0..CLUSTER_TRIES {
                    let (qy, qx, qr) = centres[cluster_rng.gen_range(0..centres.len())];
                    let phi: f64 = cluster_rng.gen_range(0.0..2.0 * std::f64::consts::PI);
                    let reach = CLUSTER_OVERLAP * (qr + 0.5 * d);
                    let (py, px) = (qy + reach * phi.sin(), qx + reach * phi.cos());
                    let apart = centres.iter().all(|&(oy, ox, or)| {
                        (oy - py).hypot(ox - px) >= CLUSTER_OVERLAP * (or + 0.5 * d) - 1e-9
                    });
                    if apart {
                        spot = Some((py, px));
                        break;
                    }
                }
                let Some(spot) = spot else { continue };
                spot
            };
            centres.push((py, px, 0.5 * d));
            let before = shape.len();
            let own = ellipse(&mut shape, (h, w), (py, px), d, aspect, theta);
            if own > 0 && 2 * (shape.len() - before) >= own {
                contributing += 1;
            }
        }
        // No pixel of another particle within the 8-neighbourhood of the new one.
        let clear = !shape.is_empty()
            && shape.iter().all(|&(y, x)| {
                (y.saturating_sub(1)..=(y + 1).min(h - 1))
                    .all(|ny| (x.saturating_sub(1)..=(x + 1).min(w - 1)).all(|nx| !mask[[ny, nx]]))
            });
        if !clear {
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
        large_left = large_left.saturating_sub(1);
        pixels.clear();
        pixels.extend(shape.iter().copied());
        let mut touches = false;
        for &(y, x) in &pixels {
            if count == target {
                break;
            }
            mask[[y, x]] = true;
            count += 1;
            touches |= y == 0 || x == 0 || y + 1 == h || x + 1 == w;
        }
        placed += 1;
        members += contributing.max(1);
        border += usize::from(touches);
    }
    // A cluster cut short by the exact count may fall apart: count what is there.
    let particles = if spec.touching > 0.0 {
        components(&mask)
    } else {
        placed
    };
    Ok((
        mask,
        CarbideTruth {
            area_fraction: count as f64 / (h * w) as f64,
            particles,
            touching_border: border,
            members: members + particles - placed.min(particles),
        },
    ))
}

/// Centre distance of a cluster's touching members, as a share of the sum of their
/// (equivalent-circle) radii: they impinge, each keeping a core of its own.
pub const CLUSTER_OVERLAP: f64 = 0.9;

/// Placements tried for each member of a cluster before it is left out.
const CLUSTER_TRIES: usize = 20;

/// Adds to `shape` the pixels of the ellipse of diameter `d` (of the circle of its area),
/// `aspect` and orientation `theta` centred at `(cy, cx)`, inside the field; returns its own
/// pixel count.
fn ellipse(
    shape: &mut std::collections::BTreeSet<(usize, usize)>,
    (h, w): (usize, usize),
    (cy, cx): (f64, f64),
    d: f64,
    aspect: f64,
    theta: f64,
) -> usize {
    let (a, b) = (0.5 * d * f64::sqrt(aspect), 0.5 * d / f64::sqrt(aspect));
    let (s, c) = theta.sin_cos();
    let r = a.ceil() as i64 + 1;
    let (y0, y1) = ((cy as i64 - r).max(0), (cy as i64 + r).min(h as i64 - 1));
    let (x0, x1) = ((cx as i64 - r).max(0), (cx as i64 + r).min(w as i64 - 1));
    let mut own = 0;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (dy, dx) = (y as f64 - cy, x as f64 - cx);
            let (u, v) = (dx * c + dy * s, -dx * s + dy * c);
            if (u / a).powi(2) + (v / b).powi(2) <= 1.0 {
                shape.insert((y as usize, x as usize));
                own += 1;
            }
        }
    }
    own
}

/// 8-connected components of `mask`.
fn components(mask: &Array2<bool>) -> usize {
    let (h, w) = mask.dim();
    let mut seen = Array2::from_elem((h, w), false);
    let mut stack = Vec::new();
    let mut n = 0;
    for ((y, x), &m) in mask.indexed_iter() {
        if !m || seen[[y, x]] {
            continue;
        }
        n += 1;
        seen[[y, x]] = true;
        stack.push((y, x));
        while let Some((py, px)) = stack.pop() {
            for ny in py.saturating_sub(1)..=(py + 1).min(h - 1) {
                for nx in px.saturating_sub(1)..=(px + 1).min(w - 1) {
                    if mask[[ny, nx]] && !seen[[ny, nx]] {
                        seen[[ny, nx]] = true;
                        stack.push((ny, nx));
                    }
                }
            }
        }
    }
    n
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
    const MATRIX: f64 = 0.30;
    const CONTRAST: f64 = 0.50;
    let rims = spec.edge_rims.clamp(0.0, 1.0);
    let (inside, outside) = if rims > 0.0 {
        let d_in = crate::morphology::squared_distance_transform(&mask);
        let d_out = crate::morphology::squared_distance_transform(&mask.mapv(|m| !m));
        (Some(d_in), Some(d_out))
    } else {
        (None, None)
    };
    let ideal = Array2::from_shape_fn(mask.dim(), |(y, x)| {
        let t = (texture[[y, x]] as f64 - lo) / span - 0.5;
        if mask[[y, x]] {
            let mut c = 1.0;
            if let Some(d) = &inside {
                // Distance from the pixel's centre to the boundary, about half a pixel less than
                // to the first matrix pixel.
                let d = (d[[y, x]].sqrt() - 0.5).max(0.0);
                c += 0.3 * rims * (-d / 1.5).exp() - 0.6 * rims * (1.0 - (-d / 8.0).exp());
            }
            MATRIX + CONTRAST * c + 0.02 * t
        } else {
            let halo = outside.as_ref().map_or(0.0, |d| {
                0.45 * rims * (-(d[[y, x]].sqrt() - 0.5).max(0.0)).exp()
            });
            MATRIX + CONTRAST * halo + 0.16 * t
        }
    });
    let mut blurred = gaussian_blur(&ideal, spec.blur_px);
    let (h, w) = mask.dim();
    if spec.gradient != 0.0 || spec.vignette != 0.0 {
        let mut art = ChaCha8Rng::seed_from_u64(spec.seed ^ 0x9a_d1e7);
        let phi: f64 = art.gen_range(0.0..2.0 * std::f64::consts::PI);
        let (s, c) = phi.sin_cos();
        let (cy, cx) = ((h as f64 - 1.0) / 2.0, (w as f64 - 1.0) / 2.0);
        let corner2 = cy * cy + cx * cx;
        // The ramp's projection spans [-reach, reach] over the field.
        let reach = (c * cx).abs() + (s * cy).abs();
        for ((y, x), v) in blurred.indexed_iter_mut() {
            let (dy, dx) = (y as f64 - cy, x as f64 - cx);
            let along = if reach > 0.0 {
                (dx * c + dy * s) / reach
            } else {
                0.0
            };
            let r2 = if corner2 > 0.0 {
                (dy * dy + dx * dx) / corner2
            } else {
                0.0
            };
            *v = (*v + 0.5 * spec.gradient * CONTRAST * along) * (1.0 - spec.vignette * r2);
        }
    }
    let full = if sixteen_bit { 65535.0 } else { 255.0 };
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed.wrapping_add(0x9e37_79b9));
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    let grey = blurred.mapv(|v| {
        let noisy = v + spec.noise * v.max(0.0).sqrt() * normal.sample(&mut rng);
        (noisy.clamp(0.0, 1.0) * full).round() as u16
    });
    Ok((grey, truth))
}

/// A carbide micrograph as an uncompressed grey TIFF (8 or 16 bit) as an FEI or a Zeiss
/// instrument writes it (`style`): the scanned area, the instrument's databar below it
/// (`max(rows / 8, 8)` rows) and its metadata, and the truth (of the scanned area). FEI: INI text
/// in tag 34682 (`[Image] ResolutionY` = the scanned rows, so `crop auto` removes the bar by the
/// metadata; `[Scan] PixelWidth` = `pixel_size_m`); Zeiss: CZ_SEM records in tag 34118
/// ([`crate::micrograph::zeiss_metadata`]; `crop auto` finds the data zone by its frame), only
/// with a pixel size. Both 15 kV, 10 mm; the resolution tags carry `pixel_size_m` when given.
pub fn carbide_tiff(
    spec: &CarbideSpec,
    bits: crate::micrograph::BitDepth,
    pixel_size_m: Option<f64>,
    style: crate::micrograph::DatabarStyle,
) -> Result<(Vec<u8>, CarbideTruth), ImageError> {
    use crate::micrograph::{
        draw_databar, fei_metadata, grey_tiff_bytes_tagged, zeiss_metadata, BitDepth, DatabarStyle,
    };
    let sixteen = bits == BitDepth::Sixteen;
    let (grey, truth) = carbide_grey(spec, sixteen)?;
    let bar = (spec.rows / 8).max(8);
    let mut written = Array2::zeros((spec.rows + bar, spec.cols));
    written
        .slice_mut(ndarray::s![..spec.rows, ..])
        .assign(&grey);
    let full = if sixteen { u16::MAX } else { 255 };
    draw_databar(&mut written, spec.rows, style, full);
    let (kv, wd) = (15_000.0, 0.01);
    let tag = match (style, pixel_size_m) {
        (DatabarStyle::FeiBand, p) => (
            crate::tiffmeta::TAG_FEI_HELIOS,
            fei_metadata(spec.cols, spec.rows, p, kv, wd),
        ),
        (DatabarStyle::ZeissBox, Some(p)) => (
            crate::tiffmeta::TAG_ZEISS,
            zeiss_metadata(spec.cols, spec.rows, p, kv, wd),
        ),
        (DatabarStyle::ZeissBox, None) => {
            return Err(ImageError::Encode {
                path: "<synthetic micrograph>".into(),
                detail: "Zeiss metadata needs a pixel size".into(),
            })
        }
    };
    Ok((
        grey_tiff_bytes_tagged(&written, bits, pixel_size_m, &[(tag.0, tag.1.as_str())])?,
        truth,
    ))
}

impl CarbideTruth {
    /// The truth as a CSV row `file,area_fraction,particles,touching_border,members` (with its
    /// header).
    pub fn csv(&self, file: &str) -> String {
        format!(
            "file,area_fraction,particles,touching_border,members\n{file},{},{},{},{}\n",
            self.area_fraction, self.particles, self.touching_border, self.members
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

    #[test]
    fn artefacts_are_what_they_say() {
        let plain = CarbideSpec {
            rows: 60,
            cols: 80,
            fraction: 0.1,
            blur_px: 0.0,
            noise: 0.0,
            ..Default::default()
        };
        let (g0, t0) = carbide_grey(&plain, true).unwrap();
        // The gradient adds a ramp of 40 % of the contrast (0.5 of full scale) peak to peak.
        let (g1, t1) = carbide_grey(
            &CarbideSpec {
                gradient: 0.4,
                ..plain.clone()
            },
            true,
        )
        .unwrap();
        assert_eq!(t0, t1, "artefacts do not move the particles");
        let diff: Vec<f64> = g1
            .iter()
            .zip(g0.iter())
            .map(|(&a, &b)| a as f64 - b as f64)
            .collect();
        let (lo, hi) = diff
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &d| (a.min(d), b.max(d)));
        let want = 0.4 * 0.5 * 65535.0;
        assert!(
            (hi - lo - want).abs() < 0.02 * want,
            "{} vs {want}",
            hi - lo
        );
        // Vignetting: the corners keep 1 - V of the signal, the centre all of it.
        let (g2, _) = carbide_grey(
            &CarbideSpec {
                vignette: 0.3,
                ..plain.clone()
            },
            true,
        )
        .unwrap();
        let corner = g2[[0, 0]] as f64 / g0[[0, 0]] as f64;
        assert!((corner - 0.7).abs() < 1e-3, "{corner}");
        // Rims: matrix pixels next to a particle glow (the halo), far ones do not.
        let (g3, _) = carbide_grey(
            &CarbideSpec {
                edge_rims: 1.0,
                ..plain.clone()
            },
            true,
        )
        .unwrap();
        let (mask, _) = carbide_mask(&plain).unwrap();
        let d_out = crate::morphology::squared_distance_transform(&mask.mapv(|m| !m));
        for ((y, x), &m) in mask.indexed_iter() {
            let rise = g3[[y, x]] as f64 - g0[[y, x]] as f64;
            if !m && d_out[[y, x]] == 1.0 {
                assert!(rise > 0.1 * 0.5 * 65535.0, "halo {rise} at {y},{x}");
            }
            if !m && d_out[[y, x]] > 100.0 {
                assert!(rise.abs() < 0.01 * 65535.0, "far {rise}");
            }
        }
    }

    #[test]
    fn touching_clusters_are_one_particle_of_several_members() {
        let spec = CarbideSpec {
            rows: 200,
            cols: 260,
            fraction: 0.1,
            touching: 1.0,
            ..Default::default()
        };
        let (mask, truth) = carbide_mask(&spec).unwrap();
        assert_eq!(mask.iter().filter(|&&m| m).count(), 5200);
        assert_eq!(truth.particles, components(&mask));
        // Clusters of 3-8: on average well above two members each.
        assert!(truth.members > 2 * truth.particles, "{truth:?}");
        // Without clusters the members are the particles.
        let (_, single) = carbide_mask(&CarbideSpec {
            touching: 0.0,
            ..spec
        })
        .unwrap();
        assert_eq!(single.members, single.particles);
    }
}
