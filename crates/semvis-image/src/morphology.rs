//! Grey-level morphology for background correction and the Euclidean distance transform, every
//! pass `O(1)` per pixel whatever the radius:
//!
//! - flat erosion, dilation, opening and closing by an octagon (the disc's eight-sided
//!   approximation; [`octagon`]) decomposed into line segments along rows, columns and both
//!   diagonals, each segment by van Herk / Gil-Werman (three comparisons per pixel);
//! - the same by a paraboloid (the "sliding paraboloid" of ImageJ's Subtract Background, the
//!   rolling ball's shape at its apex), separable into 1D lower envelopes of parabolas
//!   (Felzenszwalb and Huttenlocher 2012);
//! - white and black top-hat background correction with either element;
//! - the exact squared Euclidean distance transform, by the same lower envelopes.
//!
//! Outside the image nothing is seen: an erosion is the minimum over the part of its element
//! inside the image, a dilation the maximum (not a reflection of the image).

use ndarray::Array2;

/// Running minimum (or maximum, `max`) of `line` over the windows `[i - r, i + r]` clipped to the
/// line, written to `out`: van Herk / Gil-Werman, blocks of `2r + 1` with a forward prefix and a
/// backward suffix extreme; `scratch` is reused between calls.
fn running_extreme(line: &[f32], r: usize, max: bool, out: &mut [f32], scratch: &mut Vec<f32>) {
    let n = line.len();
    if r == 0 || n == 0 {
        out.copy_from_slice(line);
        return;
    }
    let k = 2 * r + 1;
    let identity = if max {
        f32::NEG_INFINITY
    } else {
        f32::INFINITY
    };
    let pick = |a: f32, b: f32| if max { a.max(b) } else { a.min(b) };
    // Padded line: r identities, the line, identities up to a whole number of blocks.
    let len = (n + 2 * r).div_ceil(k) * k;
    scratch.clear();
    scratch.resize(3 * len, identity);
    let (padded, rest) = scratch.split_at_mut(len);
    let (prefix, suffix) = rest.split_at_mut(len);
    padded[r..r + n].copy_from_slice(line);
    for block in (0..len).step_by(k) {
        prefix[block] = padded[block];
        for i in block + 1..block + k {
            prefix[i] = pick(prefix[i - 1], padded[i]);
        }
        suffix[block + k - 1] = padded[block + k - 1];
        for i in (block..block + k - 1).rev() {
            suffix[i] = pick(suffix[i + 1], padded[i]);
        }
    }
    // The window of output i is padded[i ..= i + 2r]: the suffix of i's block, the prefix of
    // the next up to i + 2r.
    for (i, o) in out.iter_mut().enumerate() {
        *o = pick(suffix[i], prefix[i + k - 1]);
    }
}

/// A direction of line segments on the pixel grid: (row step, column step).
#[derive(Clone, Copy)]
enum Direction {
    Row,
    Column,
    Diagonal,
    AntiDiagonal,
}

impl Direction {
    fn step(self) -> (isize, isize) {
        match self {
            Direction::Row => (0, 1),
            Direction::Column => (1, 0),
            Direction::Diagonal => (1, 1),
            Direction::AntiDiagonal => (1, -1),
        }
    }
}

/// The flat extreme of `z` over centred segments of `r` pixels each side in `direction`,
/// clipped to the field, in place.
fn line_pass(z: &mut Array2<f32>, direction: Direction, r: usize, max: bool) {
    let (h, w) = z.dim();
    if r == 0 || h == 0 || w == 0 {
        return;
    }
    let (dy, dx) = direction.step();
    // Every line starts on the top row or on the entry column (left, or right for the
    // anti-diagonal) and runs until it leaves the field.
    let mut starts: Vec<(usize, usize)> = Vec::new();
    match direction {
        Direction::Row => starts.extend((0..h).map(|y| (y, 0))),
        Direction::Column => starts.extend((0..w).map(|x| (0, x))),
        Direction::Diagonal => {
            starts.extend((0..w).map(|x| (0, x)));
            starts.extend((1..h).map(|y| (y, 0)));
        }
        Direction::AntiDiagonal => {
            starts.extend((0..w).map(|x| (0, x)));
            starts.extend((1..h).map(|y| (y, w - 1)));
        }
    }
    let (mut line, mut out, mut scratch) = (Vec::new(), Vec::new(), Vec::new());
    let mut cells = Vec::new();
    for (y0, x0) in starts {
        cells.clear();
        let (mut y, mut x) = (y0 as isize, x0 as isize);
        while y >= 0 && x >= 0 && (y as usize) < h && (x as usize) < w {
            cells.push((y as usize, x as usize));
            y += dy;
            x += dx;
        }
        line.clear();
        line.extend(cells.iter().map(|&p| z[p]));
        out.resize(line.len(), 0.0);
        running_extreme(&line, r, max, &mut out, &mut scratch);
        for (&p, &v) in cells.iter().zip(&out) {
            z[p] = v;
        }
    }
}

/// The octagon approximating a disc of radius `r` pixels, as the Minkowski sum of a square of
/// half-side `a` and diagonal and anti-diagonal segments of `m` pixels each side: `(a, m)` with
/// `a + 2m = r` (its extent along the axes) and `a + m ~ r / sqrt 2` (along the diagonals), so
/// its eight faces lie within about half a pixel of the circle; `a >= 1` keeps it solid (a sum of
/// diagonal segments alone is a checkerboard).
pub fn octagon(r: usize) -> (usize, usize) {
    if r < 3 {
        return (r, 0);
    }
    let m = ((r as f64) * (1.0 - std::f64::consts::FRAC_1_SQRT_2)).round() as usize;
    (r - 2 * m, m)
}

/// The pixel offsets `(dy, dx)` of [`octagon`]`(r)`, for references and tests.
pub fn octagon_offsets(r: usize) -> Vec<(isize, isize)> {
    let (a, m) = octagon(r);
    let (a, m) = (a as isize, m as isize);
    let mut set = std::collections::BTreeSet::new();
    for sy in -a..=a {
        for sx in -a..=a {
            for t in -m..=m {
                for u in -m..=m {
                    set.insert((sy + t + u, sx + t - u));
                }
            }
        }
    }
    set.into_iter().collect()
}

/// Flat erosion (`max = false`) or dilation of `z` by [`octagon`]`(r)`, outside the field
/// ignored: the field is padded by `r` pixels of the identity so that every intermediate
/// segment sees the whole element, then cropped.
fn flat(z: &Array2<f32>, r: usize, max: bool) -> Array2<f32> {
    let (h, w) = z.dim();
    if r == 0 || h == 0 || w == 0 {
        return z.clone();
    }
    let identity = if max {
        f32::NEG_INFINITY
    } else {
        f32::INFINITY
    };
    let mut padded = Array2::from_elem((h + 2 * r, w + 2 * r), identity);
    padded.slice_mut(ndarray::s![r..r + h, r..r + w]).assign(z);
    let (a, m) = octagon(r);
    line_pass(&mut padded, Direction::Row, a, max);
    line_pass(&mut padded, Direction::Column, a, max);
    line_pass(&mut padded, Direction::Diagonal, m, max);
    line_pass(&mut padded, Direction::AntiDiagonal, m, max);
    padded.slice(ndarray::s![r..r + h, r..r + w]).to_owned()
}

/// Flat grey-level erosion of `z` by the octagon of radius `r` pixels ([`octagon`]): at each
/// pixel the minimum over the element's pixels inside the field.
pub fn erode(z: &Array2<f32>, r: usize) -> Array2<f32> {
    flat(z, r, false)
}

/// Flat grey-level dilation of `z` by the octagon of radius `r` pixels: the maximum over the
/// element's pixels inside the field.
pub fn dilate(z: &Array2<f32>, r: usize) -> Array2<f32> {
    flat(z, r, true)
}

/// Grey-level opening (erosion, then dilation) by the octagon of radius `r` pixels: removes the
/// bright features the element does not fit in, keeps the rest exactly.
pub fn open(z: &Array2<f32>, r: usize) -> Array2<f32> {
    dilate(&erode(z, r), r)
}

/// Grey-level closing (dilation, then erosion) by the octagon of radius `r` pixels: fills the
/// dark features the element does not fit in.
pub fn close(z: &Array2<f32>, r: usize) -> Array2<f32> {
    erode(&dilate(z, r), r)
}

/// The lower envelope `out[p] = min_q f[q] + c (p - q)^2` (`c > 0`) in `O(n)` (Felzenszwalb and
/// Huttenlocher); positions where `f` is `+inf` carry no parabola (all `+inf`: `out` all
/// `+inf`). `v` and `zs` are scratch.
fn lower_envelope(f: &[f64], c: f64, out: &mut [f64], v: &mut Vec<usize>, zs: &mut Vec<f64>) {
    v.clear();
    zs.clear();
    // Where the parabola at q overtakes the one at p (p < q).
    let cross = |p: usize, q: usize| {
        ((f[q] + c * (q * q) as f64) - (f[p] + c * (p * p) as f64)) / (2.0 * c * (q - p) as f64)
    };
    for (q, &fq) in f.iter().enumerate() {
        if fq == f64::INFINITY {
            continue;
        }
        while let Some(&p) = v.last() {
            let s = cross(p, q);
            if s <= *zs.last().expect("one boundary per parabola") {
                v.pop();
                zs.pop();
            } else {
                break;
            }
        }
        let s = match v.last() {
            Some(&p) => cross(p, q),
            None => f64::NEG_INFINITY,
        };
        v.push(q);
        zs.push(s);
    }
    if v.is_empty() {
        out.fill(f64::INFINITY);
        return;
    }
    let mut k = 0;
    for (p, o) in out.iter_mut().enumerate() {
        while k + 1 < v.len() && zs[k + 1] < p as f64 {
            k += 1;
        }
        let d = p as f64 - v[k] as f64;
        *o = f[v[k]] + c * d * d;
    }
}

/// `min_q f(q) + c |p - q|^2` over the whole field, rows then columns (separable), in place.
fn parabolic_envelope(f: &mut Array2<f64>, c: f64) {
    let (h, w) = f.dim();
    let (mut v, mut zs) = (Vec::new(), Vec::new());
    let mut line = Vec::new();
    let mut out = Vec::new();
    for y in 0..h {
        line.clear();
        line.extend(f.row(y).iter().copied());
        out.resize(w, 0.0);
        lower_envelope(&line, c, &mut out, &mut v, &mut zs);
        f.row_mut(y).iter_mut().zip(&out).for_each(|(a, &b)| *a = b);
    }
    for x in 0..w {
        line.clear();
        line.extend(f.column(x).iter().copied());
        out.resize(h, 0.0);
        lower_envelope(&line, c, &mut out, &mut v, &mut zs);
        f.column_mut(x)
            .iter_mut()
            .zip(&out)
            .for_each(|(a, &b)| *a = b);
    }
}

/// Erosion of `z` by the paraboloid `s(d) = -c |d|^2` (`d` in pixels, `c` grey levels per
/// pixel squared): `min_q z(q) + c |p - q|^2` over the field, exact, `O(1)` per pixel.
pub fn erode_paraboloid(z: &Array2<f32>, c: f64) -> Array2<f32> {
    let mut f = z.mapv(f64::from);
    parabolic_envelope(&mut f, c);
    f.mapv(|v| v as f32)
}

/// Dilation by the same paraboloid: `max_q z(q) - c |p - q|^2`.
pub fn dilate_paraboloid(z: &Array2<f32>, c: f64) -> Array2<f32> {
    let mut f = z.mapv(|v| -f64::from(v));
    parabolic_envelope(&mut f, c);
    f.mapv(|v| -v as f32)
}

/// The curvature `c` of [`erode_paraboloid`] that the rolling ball of radius `r` pixels has at
/// its apex, `1 / (2r)` in units of 1/255 of the field's grey range per pixel squared (ImageJ
/// measures its ball in grey levels of an 8-bit image: a ball of radius 50 is 50 levels deep),
/// in the field's own grey levels.
pub fn ball_curvature(z: &Array2<f32>, r: f64) -> f64 {
    let (lo, hi) = z
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let range = if hi > lo { (hi - lo) as f64 } else { 1.0 };
    range / 255.0 / (2.0 * r.max(f64::MIN_POSITIVE))
}

/// The structuring element of a background correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Element {
    /// The flat octagon of this radius, pixels ([`octagon`]).
    Octagon(usize),
    /// The paraboloid of this rolling-ball radius, pixels ([`ball_curvature`]).
    Ball(f64),
}

/// The background of `z` under `element`: the opening when the phase is bright, the closing
/// when it is dark (`invert`): what the element can reach without entering the particles.
pub fn background(z: &Array2<f32>, element: Element, invert: bool) -> Array2<f32> {
    match element {
        Element::Octagon(r) if invert => close(z, r),
        Element::Octagon(r) => open(z, r),
        Element::Ball(r) => {
            let c = ball_curvature(z, r);
            if invert {
                erode_paraboloid(&dilate_paraboloid(z, c), c)
            } else {
                dilate_paraboloid(&erode_paraboloid(z, c), c)
            }
        }
    }
}

/// Top-hat background correction: `z` minus its [`background`] under `element`, plus the
/// background's mean (so grey levels keep their meaning): the white top-hat for a bright phase,
/// the black one for a dark phase (`invert`). Particles wider than the element are flattened
/// with the background: choose it larger than the largest particle.
pub fn subtract_background(z: &Array2<f32>, element: Element, invert: bool) -> Array2<f32> {
    let bg = background(z, element, invert);
    let mean = bg.iter().map(|&v| v as f64).sum::<f64>() / bg.len().max(1) as f64;
    Array2::from_shape_fn(z.dim(), |p| (z[p] as f64 - bg[p] as f64 + mean) as f32)
}

/// The exact squared Euclidean distance, pixels squared, from each pixel of `mask` to the
/// nearest pixel outside it (0 outside; the field's border is not background; no pixel outside:
/// `+inf`).
pub fn squared_distance_transform(mask: &Array2<bool>) -> Array2<f64> {
    let (h, w) = mask.dim();
    // Along the rows the distance is to the nearest matrix pixel of the row: two scans.
    let mut f = Array2::from_elem((h, w), f64::INFINITY);
    for y in 0..h {
        let mut last: Option<usize> = None;
        for x in 0..w {
            if !mask[[y, x]] {
                last = Some(x);
            }
            if let Some(l) = last {
                f[[y, x]] = ((x - l) * (x - l)) as f64;
            }
        }
        let mut next: Option<usize> = None;
        for x in (0..w).rev() {
            if !mask[[y, x]] {
                next = Some(x);
            }
            if let Some(n) = next {
                f[[y, x]] = f[[y, x]].min(((n - x) * (n - x)) as f64);
            }
        }
    }
    // Down the columns, the lower envelope of those squared row distances.
    let (mut v, mut zs) = (Vec::new(), Vec::new());
    let (mut line, mut out) = (vec![0.0; h], vec![0.0; h]);
    for x in 0..w {
        for (l, a) in line.iter_mut().zip(f.column(x).iter()) {
            *l = *a;
        }
        lower_envelope(&line, 1.0, &mut out, &mut v, &mut zs);
        f.column_mut(x)
            .iter_mut()
            .zip(&out)
            .for_each(|(a, &b)| *a = b);
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filters::lcg;

    fn random(h: usize, w: usize, seed: u64) -> Array2<f32> {
        let mut st = seed;
        Array2::from_shape_fn((h, w), |_| (255.0 * lcg(&mut st)).round() as f32)
    }

    /// The flat extreme over the element's offsets inside the field, pixel by pixel.
    fn brute_flat(z: &Array2<f32>, offsets: &[(isize, isize)], max: bool) -> Array2<f32> {
        let (h, w) = z.dim();
        Array2::from_shape_fn((h, w), |(y, x)| {
            let mut best = if max {
                f32::NEG_INFINITY
            } else {
                f32::INFINITY
            };
            for &(dy, dx) in offsets {
                let (yy, xx) = (y as isize + dy, x as isize + dx);
                if yy >= 0 && xx >= 0 && (yy as usize) < h && (xx as usize) < w {
                    let v = z[[yy as usize, xx as usize]];
                    best = if max { best.max(v) } else { best.min(v) };
                }
            }
            best
        })
    }

    #[test]
    fn the_running_extreme_equals_the_window_scan() {
        let mut st = 9u64;
        let mut scratch = Vec::new();
        for n in [1usize, 2, 5, 7, 16, 33] {
            let line: Vec<f32> = (0..n).map(|_| lcg(&mut st) as f32).collect();
            for r in [1usize, 2, 3, 8, 40] {
                for max in [false, true] {
                    let mut out = vec![0.0; n];
                    running_extreme(&line, r, max, &mut out, &mut scratch);
                    for (i, &got) in out.iter().enumerate() {
                        let lo = i.saturating_sub(r);
                        let hi = (i + r).min(n - 1);
                        let w = line[lo..=hi].iter().copied();
                        let want = if max {
                            w.fold(f32::NEG_INFINITY, f32::max)
                        } else {
                            w.fold(f32::INFINITY, f32::min)
                        };
                        assert_eq!(got, want, "n {n} r {r} max {max} i {i}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_octagon_is_disc_like_and_solid() {
        assert_eq!(octagon(10), (4, 3));
        assert_eq!(octagon(2), (2, 0));
        for r in [1usize, 3, 5, 10, 17] {
            let offs = octagon_offsets(r);
            let set: std::collections::HashSet<_> = offs.iter().copied().collect();
            let r = r as isize;
            // Extent r along the axes, no holes inside its bounding rows.
            assert!(set.contains(&(0, r)) && set.contains(&(-r, 0)));
            assert!(!set.contains(&(0, r + 1)));
            for &(dy, dx) in &offs {
                // Within half a pixel plus the lattice of the circle of radius r * 1.09 (a
                // regular octagon's corners lie at r / cos(22.5 deg)).
                let d = ((dy * dy + dx * dx) as f64).sqrt();
                assert!(d <= r as f64 * 1.0824 + 0.71, "{r}: {dy},{dx}");
            }
            for dy in -r..=r {
                let row: Vec<isize> = offs.iter().filter(|o| o.0 == dy).map(|o| o.1).collect();
                let (lo, hi) = (row.iter().min().unwrap(), row.iter().max().unwrap());
                assert_eq!(row.len() as isize, hi - lo + 1, "hole in row {dy} of {r}");
            }
        }
    }

    #[test]
    fn flat_morphology_equals_the_brute_force_element_scan() {
        for (h, w, r, seed) in [
            (9, 11, 1, 1),
            (13, 7, 3, 2),
            (20, 25, 5, 3),
            (1, 12, 4, 4),
            (12, 1, 4, 5),
            (16, 16, 10, 6),
        ] {
            let z = random(h, w, seed);
            let offs = octagon_offsets(r);
            let e = brute_flat(&z, &offs, false);
            let d = brute_flat(&z, &offs, true);
            assert_eq!(erode(&z, r), e, "{h}x{w} r {r}");
            assert_eq!(dilate(&z, r), d, "{h}x{w} r {r}");
            assert_eq!(open(&z, r), brute_flat(&e, &offs, true), "{h}x{w} r {r}");
            assert_eq!(close(&z, r), brute_flat(&d, &offs, false), "{h}x{w} r {r}");
            // The top-hat is never negative; the opening never above the field.
            let o = open(&z, r);
            assert!(o.iter().zip(z.iter()).all(|(a, b)| a <= b));
        }
    }

    #[test]
    fn paraboloid_morphology_equals_the_brute_force_scan() {
        for (h, w, c, seed) in [
            (8, 9, 0.5, 7),
            (15, 12, 3.0, 8),
            (1, 10, 1.0, 9),
            (10, 1, 0.1, 10),
        ] {
            let z = random(h, w, seed);
            let brute = |f: &Array2<f32>, sign: f64| {
                Array2::from_shape_fn((h, w), |(y, x)| {
                    let mut best = f64::INFINITY;
                    for ((yy, xx), &v) in f.indexed_iter() {
                        let d2 =
                            ((y as f64 - yy as f64).powi(2) + (x as f64 - xx as f64).powi(2)) * c;
                        best = best.min(sign * v as f64 + d2);
                    }
                    (sign * best) as f32
                })
            };
            let e = erode_paraboloid(&z, c);
            let d = dilate_paraboloid(&z, c);
            for (a, b) in e.iter().zip(brute(&z, 1.0).iter()) {
                assert!((a - b).abs() < 1e-3, "erosion {a} {b}");
            }
            for (a, b) in d.iter().zip(brute(&z, -1.0).iter()) {
                assert!((a - b).abs() < 1e-3, "dilation {a} {b}");
            }
        }
    }

    #[test]
    fn the_white_top_hat_flattens_a_ramp_and_keeps_small_bumps() {
        // A linear ramp is opened to itself by a flat element: the ramp has no bright feature,
        // and a bump narrower than the element stands on a flat background after the top-hat.
        let (h, w) = (40, 60);
        let ramp = Array2::from_shape_fn((h, w), |(y, x)| (x as f32) * 0.5 + (y as f32) * 0.25);
        let mut z = ramp.clone();
        for y in 18..22 {
            for x in 28..32 {
                z[[y, x]] += 50.0;
            }
        }
        // The paraboloid's minimiser on a plane of slope a lies a / (2c) away (11 px for
        // Ball(8) here): farther than that from the border it, too, opens the plane to itself.
        for element in [Element::Octagon(6), Element::Ball(8.0)] {
            let bg = background(&z, element, false);
            let flat = subtract_background(&z, element, false);
            assert!(bg[[20, 30]] < ramp[[20, 30]] + 1.0, "{element:?}");
            let away = [(20, 45), (15, 15), (25, 20)];
            for p in away {
                assert!(
                    (bg[p] - ramp[p]).abs() < 1e-3,
                    "{element:?} at {p:?}: {} vs {}",
                    bg[p],
                    ramp[p]
                );
            }
            // Beside the bump the element's lowest point may fall on it (a vertex of the octagon
            // on a slope): the background there rises by at most the slope, 0.5 levels a pixel.
            let bump = flat[[20, 30]] - flat[[20, 45]];
            assert!((bump - 50.0).abs() <= 0.5 + 1e-3, "{element:?}: {bump}");
        }
        // Black top-hat: a dark pit comes out the same on the inverted field.
        let neg = z.mapv(|v| -v);
        let a = subtract_background(&z, Element::Octagon(6), false);
        let b = subtract_background(&neg, Element::Octagon(6), true);
        for (p, q) in a.iter().zip(b.iter()) {
            assert!((p + q).abs() < 1e-3);
        }
    }

    #[test]
    fn the_distance_transform_equals_the_nearest_background_scan() {
        let mut st = 11u64;
        for (h, w, p) in [(10, 12, 0.8), (17, 9, 0.95), (1, 8, 0.6), (6, 6, 0.5)] {
            let mask = Array2::from_shape_fn((h, w), |_| lcg(&mut st) < p);
            let d = squared_distance_transform(&mask);
            let outside: Vec<(usize, usize)> = mask
                .indexed_iter()
                .filter(|(_, &m)| !m)
                .map(|(q, _)| q)
                .collect();
            for ((y, x), &m) in mask.indexed_iter() {
                let want = if !m {
                    0.0
                } else {
                    outside
                        .iter()
                        .map(|&(yy, xx)| {
                            (y as f64 - yy as f64).powi(2) + (x as f64 - xx as f64).powi(2)
                        })
                        .fold(f64::INFINITY, f64::min)
                };
                assert_eq!(d[[y, x]], want, "{h}x{w} at {y},{x}");
            }
        }
        // A disc of radius 5 around (10, 10) in a 21x21 field: the nearest pixel outside it is
        // at offset (1, 5), the least sum of two squares above 25.
        let disc = Array2::from_shape_fn((21, 21), |(y, x)| {
            (y as f64 - 10.0).powi(2) + (x as f64 - 10.0).powi(2) <= 25.0
        });
        assert_eq!(squared_distance_transform(&disc)[[10, 10]], 26.0);
    }
}
