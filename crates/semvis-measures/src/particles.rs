//! The particle table of a phase mask: one row per 8-connected particle, as Fiji's Analyze
//! Particles or scikit-image's `regionprops_table` give it, and the outlines the overlay draws.
//!
//! Definitions (pixel units; `*_um` columns multiply by the pixel size in micrometres):
//! - `id`: 1, 2, ... in the order of the particles' first pixels, row by row (scikit-image's
//!   `label` numbers them the same way).
//! - `area_px`: pixels; `centroid_x_px`, `centroid_y_px`: the mean column and row index of its
//!   pixels (scikit-image's `centroid` is `(row, col)`).
//! - `equivalent_diameter`: `sqrt(4 A / pi)` (scikit-image's `equivalent_diameter_area`).
//! - `perimeter`: scikit-image's `perimeter` estimator (4-connectivity): the pixels of the
//!   particle with a 4-neighbour outside it are its boundary; each boundary pixel is weighted by
//!   how its boundary neighbours lie (code `1 + 2 * (4-neighbours on the boundary) + 10 *
//!   (diagonal neighbours on the boundary)`: 1 for codes 5, 7, 15, 17, 25, 27; sqrt 2 for 21, 33;
//!   (1 + sqrt 2) / 2 for 13, 23; 0 otherwise). A single pixel has perimeter 0 and a one-pixel
//!   line of n pixels n - 2, as there.
//! - `feret_max`, `feret_min`: the largest and smallest caliper width of the union of the
//!   particle's pixel squares (rotating calipers over the convex hull of the pixel corners); a
//!   single pixel is sqrt 2 and 1. scikit-image measures the maximum on a marching-squares contour
//!   of the convex hull image (through pixel-edge midpoints, not corners), so the two differ by
//!   less than one pixel.
//! - `aspect_ratio`: `feret_max / feret_min`; `circularity`: `4 pi A / P^2` (none when `P` is 0).
//! - `touching_border`: a pixel in the first or last row or column (its true size is unknown).

use crate::phase::{label_runs, label_runs_of, Blob, Connectivity, LabelledRun};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// One particle (see the module docs for the definitions).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Particle {
    /// 1-based, in raster order of the first pixel.
    pub id: u32,
    /// Mean column index of the pixels.
    pub centroid_x_px: f64,
    /// Mean row index of the pixels.
    pub centroid_y_px: f64,
    /// Pixels.
    pub area_px: usize,
    /// `sqrt(4 A / pi)`, pixels.
    pub equivalent_diameter_px: f64,
    /// Largest caliper width, pixels.
    pub feret_max_px: f64,
    /// Smallest caliper width, pixels.
    pub feret_min_px: f64,
    /// `feret_max / feret_min`.
    pub aspect_ratio: f64,
    /// Perimeter estimate, pixels.
    pub perimeter_px: f64,
    /// `4 pi A / P^2`; `None` when the perimeter is 0.
    pub circularity: Option<f64>,
    /// A pixel on the image border.
    pub touching_border: bool,
}

/// The particles of a mask and its label image.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledParticles {
    /// Per pixel: 0 outside the phase, else the particle's `id`.
    pub labels: Array2<u32>,
    /// The particles, by `id`.
    pub particles: Vec<Particle>,
}

/// Weight of a boundary pixel's neighbourhood code (see the module docs).
fn perimeter_weight(code: u32) -> f64 {
    match code {
        5 | 7 | 15 | 17 | 25 | 27 => 1.0,
        21 | 33 => std::f64::consts::SQRT_2,
        13 | 23 => (1.0 + std::f64::consts::SQRT_2) / 2.0,
        _ => 0.0,
    }
}

/// Pixels of `labels` (non-zero) with a 4-neighbour outside their particle or outside the image.
pub fn boundary(labels: &Array2<u32>) -> Array2<bool> {
    let (h, w) = labels.dim();
    Array2::from_shape_fn((h, w), |(y, x)| {
        let l = labels[[y, x]];
        l != 0
            && (y == 0
                || x == 0
                || y + 1 == h
                || x + 1 == w
                || labels[[y - 1, x]] != l
                || labels[[y + 1, x]] != l
                || labels[[y, x - 1]] != l
                || labels[[y, x + 1]] != l)
    })
}

/// `mask` with its holes filled: background pixels (4-connected, as SciPy's
/// `binary_fill_holes`) that the image border cannot reach become phase.
pub fn fill_holes(mask: &Array2<bool>) -> Array2<bool> {
    // Holes are the 4-connected background components that do not reach the border: label the
    // background's row runs and fill those of enclosed components (a pass over runs, not a
    // flood over every background pixel).
    let (blobs, runs) = label_runs_of(mask, false, Connectivity::Four);
    let mut filled = mask.clone();
    for &(y, start, end, k) in &runs {
        if !blobs[k as usize].border {
            filled.slice_mut(ndarray::s![y, start..end]).fill(true);
        }
    }
    filled
}

/// `mask` without its 8-connected particles of fewer than `min_area` pixels.
pub fn remove_small(mask: &Array2<bool>, min_area: usize) -> Array2<bool> {
    if min_area <= 1 {
        return mask.clone();
    }
    let (blobs, runs) = label_runs(mask);
    let mut kept = mask.clone();
    for &(y, start, end, k) in &runs {
        if blobs[k as usize].area < min_area {
            for x in start..end {
                kept[[y, x]] = false;
            }
        }
    }
    kept
}

/// Convex hull (counter-clockwise, no collinear points) of integer points, by the monotone chain.
fn hull(mut p: Vec<(i64, i64)>) -> Vec<(i64, i64)> {
    p.sort_unstable();
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (i64, i64), a: (i64, i64), b: (i64, i64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut lower: Vec<(i64, i64)> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<(i64, i64)> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// The largest and the smallest caliper width of a convex polygon (the hull's vertices).
fn feret(hull: &[(i64, i64)]) -> (f64, f64) {
    let n = hull.len();
    let mut max2 = 0i64;
    for i in 0..n {
        for j in i + 1..n {
            let (dx, dy) = (hull[i].0 - hull[j].0, hull[i].1 - hull[j].1);
            max2 = max2.max(dx * dx + dy * dy);
        }
    }
    // The smallest width lies across one of the edges: the farthest vertex from its line.
    let mut min = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (hull[i], hull[(i + 1) % n]);
        let (ex, ey) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
        let len = (ex * ex + ey * ey).sqrt();
        if len == 0.0 {
            continue;
        }
        let far = hull
            .iter()
            .map(|&q| ((q.0 - a.0) as f64 * ey - (q.1 - a.1) as f64 * ex).abs() / len)
            .fold(0.0, f64::max);
        min = min.min(far);
    }
    (
        (max2 as f64).sqrt(),
        if min.is_finite() { min } else { 0.0 },
    )
}

/// The particle table of `mask` (8-connected particles; see the module docs).
pub fn particle_table(mask: &Array2<bool>) -> LabelledParticles {
    let (blobs, runs) = label_runs(mask);
    table_from_runs(mask.dim(), &blobs, &runs)
}

/// The particle table of an `(h, w)` mask already labelled into `blobs` and their `runs`.
pub(crate) fn table_from_runs(
    (h, w): (usize, usize),
    blobs: &[Blob],
    runs: &[LabelledRun],
) -> LabelledParticles {
    let mut labels = Array2::<u32>::zeros((h, w));
    let mut corners: Vec<Vec<(i64, i64)>> = vec![Vec::new(); blobs.len()];
    for &(y, start, end, k) in runs {
        for x in start..end {
            labels[[y, x]] = k + 1;
        }
        let (y, s, e) = (y as i64, start as i64, end as i64);
        corners[k as usize].extend([(s, y), (e, y), (s, y + 1), (e, y + 1)]);
    }
    let edge = boundary(&labels);
    let mut perimeter = vec![0.0f64; blobs.len()];
    let on_edge = |y: isize, x: isize| -> bool {
        y >= 0 && x >= 0 && (y as usize) < h && (x as usize) < w && edge[[y as usize, x as usize]]
    };
    for y in 0..h {
        for x in 0..w {
            if !edge[[y, x]] {
                continue;
            }
            let (yi, xi) = (y as isize, x as isize);
            let four = [(-1, 0), (1, 0), (0, -1), (0, 1)]
                .iter()
                .filter(|(dy, dx)| on_edge(yi + dy, xi + dx))
                .count() as u32;
            let diagonal = [(-1, -1), (-1, 1), (1, -1), (1, 1)]
                .iter()
                .filter(|(dy, dx)| on_edge(yi + dy, xi + dx))
                .count() as u32;
            perimeter[labels[[y, x]] as usize - 1] +=
                perimeter_weight(1 + 2 * four + 10 * diagonal);
        }
    }
    let particles = blobs
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let area = b.area as f64;
            let (feret_max, feret_min) = feret(&hull(std::mem::take(&mut corners[k])));
            let p = perimeter[k];
            Particle {
                id: k as u32 + 1,
                centroid_x_px: b.sum_x / area,
                centroid_y_px: b.sum_y / area,
                area_px: b.area,
                equivalent_diameter_px: (4.0 * area / std::f64::consts::PI).sqrt(),
                feret_max_px: feret_max,
                feret_min_px: feret_min,
                aspect_ratio: feret_max / feret_min,
                perimeter_px: p,
                circularity: (p > 0.0).then(|| 4.0 * std::f64::consts::PI * area / (p * p)),
                touching_border: b.border,
            }
        })
        .collect();
    LabelledParticles { labels, particles }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(h: usize, w: usize, on: &[(usize, usize)]) -> Array2<bool> {
        let mut m = Array2::from_elem((h, w), false);
        for &p in on {
            m[p] = true;
        }
        m
    }

    fn block(y0: usize, x0: usize, rows: usize, cols: usize) -> Vec<(usize, usize)> {
        (y0..y0 + rows)
            .flat_map(|y| (x0..x0 + cols).map(move |x| (y, x)))
            .collect()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn a_square_worked_by_hand() {
        // A 3x3 square at rows 2-4, columns 3-5 of a 8x9 field.
        let t = particle_table(&mask(8, 9, &block(2, 3, 3, 3)));
        assert_eq!(t.particles.len(), 1);
        let p = &t.particles[0];
        assert_eq!((p.id, p.area_px, p.touching_border), (1, 9, false));
        assert_eq!((p.centroid_x_px, p.centroid_y_px), (4.0, 3.0));
        assert!(close(
            p.equivalent_diameter_px,
            (36.0 / std::f64::consts::PI).sqrt()
        ));
        // The ring of 8 boundary pixels: corners code 1 + 2*2 = 5, edges 1 + 2*2 + 10*2 = 25,
        // weight 1 each.
        assert!(close(p.perimeter_px, 8.0));
        assert!(close(
            p.circularity.unwrap(),
            4.0 * std::f64::consts::PI * 9.0 / 64.0
        ));
        // The 3x3 square of pixel squares: diagonal 3 sqrt 2, width 3.
        assert!(close(p.feret_max_px, 18f64.sqrt()));
        assert!(close(p.feret_min_px, 3.0));
        assert!(close(p.aspect_ratio, 2f64.sqrt()));
        assert_eq!(t.labels.iter().filter(|&&l| l == 1).count(), 9);
    }

    #[test]
    fn a_pixel_a_line_and_an_l() {
        let mut on = vec![(1, 1)];
        on.extend(block(3, 1, 1, 5)); // a 1x5 line
        on.extend([(6, 1), (7, 1), (8, 1), (8, 2), (8, 3)]); // an L of 5 pixels
        let t = particle_table(&mask(10, 8, &on));
        assert_eq!(t.particles.len(), 3);
        let (dot, line, l) = (&t.particles[0], &t.particles[1], &t.particles[2]);
        // One pixel: no boundary neighbours, perimeter 0 (scikit-image's too); no circularity.
        assert_eq!(
            (dot.area_px, dot.perimeter_px, dot.circularity),
            (1, 0.0, None)
        );
        assert!(close(dot.feret_max_px, 2f64.sqrt()) && close(dot.feret_min_px, 1.0));
        // A line of 5: the ends have code 3 (weight 0), the middle three code 5.
        assert!(close(line.perimeter_px, 3.0));
        assert!(close(line.feret_max_px, 26f64.sqrt()) && close(line.feret_min_px, 1.0));
        assert_eq!((line.centroid_x_px, line.centroid_y_px), (3.0, 3.0));
        // The L (rows 6-8 of column 1, then columns 2-3 of row 8): ends code 3 (0), the bend
        // (8,1) has two 4-neighbours on the boundary (code 5), (7,1) code 5 + 10 (diagonal
        // (8,2)) = 15, (8,2) likewise 15: perimeter 3.
        assert!(close(l.perimeter_px, 3.0));
        assert!(close(l.centroid_x_px, (1.0 + 1.0 + 1.0 + 2.0 + 3.0) / 5.0));
        assert!(close(l.centroid_y_px, (6.0 + 7.0 + 8.0 * 3.0) / 5.0));
        // Hull of the corners: (1,6), (2,6), (4,8), (4,9), (1,9): widest from (1,6) to (4,9).
        assert!(close(l.feret_max_px, 18f64.sqrt()));
        assert!(!l.touching_border);
    }

    #[test]
    fn discs_diagonal_joins_and_the_border() {
        // A disc of radius 6 (pixel centres within 6 of (10, 10)), two pixels joined at a corner
        // (one particle, 8-connected) and a block on the border.
        let mut on: Vec<(usize, usize)> = (0..21)
            .flat_map(|y| (0..21).map(move |x| (y, x)))
            .filter(|&(y, x)| {
                let (dy, dx) = (y as f64 - 10.0, x as f64 - 10.0);
                dy * dy + dx * dx <= 36.0
            })
            .collect();
        let disc_area = on.len();
        on.extend([(21, 2), (22, 3)]);
        on.extend(block(20, 25, 4, 3));
        let t = particle_table(&mask(24, 28, &on));
        assert_eq!(t.particles.len(), 3);
        let disc = &t.particles[0];
        assert_eq!(disc.area_px, disc_area);
        assert_eq!((disc.centroid_x_px, disc.centroid_y_px), (10.0, 10.0));
        // scikit-image 0.25's regionprops of this same mask (computed once, recorded here):
        // perimeters 38.62741699796952, 10 and 0; feret_diameter_max 13.1529, 4.4721, 2.2361
        // (on a contour of the hull image rather than the pixel corners: within a pixel).
        assert!((disc.perimeter_px - 38.62741699796952).abs() < 1e-9);
        assert!((disc.circularity.unwrap() - 1.0).abs() < 0.1);
        assert!((disc.feret_max_px - disc.feret_min_px).abs() < 1.5);
        let (pair, edge) = (&t.particles[2], &t.particles[1]);
        assert_eq!(pair.area_px, 2);
        assert!(edge.touching_border && !pair.touching_border);
        assert_eq!(edge.area_px, 12);
        assert_eq!((edge.centroid_y_px, edge.centroid_x_px), (21.5, 26.0));
        assert_eq!((edge.perimeter_px, pair.perimeter_px), (10.0, 0.0));
        for (p, skimage) in [
            (disc, 13.152946437965905),
            (edge, 4.47213595499958),
            (pair, 2.23606797749979),
        ] {
            let d = p.feret_max_px - skimage;
            assert!(d.abs() < 1.0, "feret {} vs {skimage}", p.feret_max_px);
        }
    }

    #[test]
    fn holes_are_filled_unless_the_border_reaches_them() {
        // A ring (hole of 3x3), and a U open to the border: only the ring's hole is filled.
        let mut on = block(1, 1, 5, 5);
        on.retain(|&(y, x)| !((2..5).contains(&y) && (2..5).contains(&x)));
        on.extend([(7, 0), (7, 2), (8, 0), (8, 2), (6, 0), (6, 1), (6, 2)]);
        let m = mask(9, 7, &on);
        let f = fill_holes(&m);
        assert_eq!(f.iter().filter(|&&v| v).count(), 25 + 7);
        assert!(f[[3, 3]] && !f[[8, 1]] && !f[[7, 1]]);
        // A diagonal gap is not a way out for the background (4-connected): the hole of a
        // ring closed only diagonally is still a hole.
        let diag = mask(5, 5, &[(1, 2), (2, 1), (2, 3), (3, 2)]);
        assert!(fill_holes(&diag)[[2, 2]]);
    }

    #[test]
    fn small_particles_are_removed_and_the_rest_kept() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..30 {
            let (h, w) = (rng.gen_range(1..25), rng.gen_range(1..25));
            let m = Array2::from_shape_fn((h, w), |_| rng.gen_bool(0.3));
            let min = rng.gen_range(1..6);
            let kept = remove_small(&m, min);
            let before = particle_table(&m);
            let after = particle_table(&kept);
            let expected: Vec<usize> = before
                .particles
                .iter()
                .map(|p| p.area_px)
                .filter(|&a| a >= min)
                .collect();
            let got: Vec<usize> = after.particles.iter().map(|p| p.area_px).collect();
            assert_eq!(got, expected);
            // Nothing added: the kept pixels are a subset of the mask.
            assert!(kept.iter().zip(m.iter()).all(|(&k, &o)| !k || o));
        }
    }

    /// Against a flood fill and the definitions computed pixel by pixel, on random masks.
    #[test]
    fn agrees_with_a_flood_fill_on_random_masks() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            let (h, w) = (rng.gen_range(1..20), rng.gen_range(1..20));
            let m = Array2::from_shape_fn((h, w), |_| rng.gen_bool(0.45));
            let t = particle_table(&m);
            let mut seen = Array2::<u32>::zeros((h, w));
            let mut next = 0u32;
            for y in 0..h {
                for x in 0..w {
                    if !m[[y, x]] || seen[[y, x]] != 0 {
                        continue;
                    }
                    next += 1;
                    let mut stack = vec![(y, x)];
                    seen[[y, x]] = next;
                    let (mut n, mut sy, mut sx) = (0usize, 0.0, 0.0);
                    while let Some((cy, cx)) = stack.pop() {
                        n += 1;
                        sy += cy as f64;
                        sx += cx as f64;
                        for dy in -1i64..=1 {
                            for dx in -1i64..=1 {
                                let (ny, nx) = (cy as i64 + dy, cx as i64 + dx);
                                if ny < 0 || nx < 0 || ny >= h as i64 || nx >= w as i64 {
                                    continue;
                                }
                                let (ny, nx) = (ny as usize, nx as usize);
                                if m[[ny, nx]] && seen[[ny, nx]] == 0 {
                                    seen[[ny, nx]] = next;
                                    stack.push((ny, nx));
                                }
                            }
                        }
                    }
                    let p = &t.particles[next as usize - 1];
                    assert_eq!(p.area_px, n);
                    assert!((p.centroid_y_px - sy / n as f64).abs() < 1e-9);
                    assert!((p.centroid_x_px - sx / n as f64).abs() < 1e-9);
                    assert!(p.feret_max_px >= p.feret_min_px && p.feret_min_px >= 1.0);
                }
            }
            assert_eq!(t.particles.len(), next as usize);
            assert_eq!(t.labels, seen, "labels in raster order of first pixels");
        }
    }

    /// Fill holes against its definition pixel by pixel: a matrix pixel is a hole when no
    /// 4-connected path of matrix pixels leads from it to the border (a flood from each pixel).
    #[test]
    fn fill_holes_agrees_with_a_flood_from_every_pixel() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..40 {
            let (h, w) = (rng.gen_range(1..14), rng.gen_range(1..14));
            let m = Array2::from_shape_fn((h, w), |_| rng.gen_bool(0.6));
            let filled = fill_holes(&m);
            for ((y, x), &on) in m.indexed_iter() {
                let reaches_border = !on && {
                    let mut seen = Array2::from_elem((h, w), false);
                    let mut stack = vec![(y, x)];
                    seen[[y, x]] = true;
                    let mut found = false;
                    while let Some((cy, cx)) = stack.pop() {
                        if cy == 0 || cx == 0 || cy + 1 == h || cx + 1 == w {
                            found = true;
                            break;
                        }
                        for (ny, nx) in [(cy - 1, cx), (cy + 1, cx), (cy, cx - 1), (cy, cx + 1)] {
                            if !m[[ny, nx]] && !seen[[ny, nx]] {
                                seen[[ny, nx]] = true;
                                stack.push((ny, nx));
                            }
                        }
                    }
                    found
                };
                assert_eq!(filled[[y, x]], on || !reaches_border, "{h}x{w} at {y},{x}");
            }
        }
    }
}
