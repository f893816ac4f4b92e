//! Box counting and differential box counting: known dimensions, naive references, bad input.

use ndarray::Array2;
use semvis_fractal::boxcount::{binarize, count_boxes, outline};
use semvis_fractal::{
    box_dimension, box_dimension_of_mask, differential_box_counting, otsu_threshold, BoxOptions,
    FractalError,
};

/// Small deterministic pseudo-random numbers (a 64-bit LCG), independent of the crate's code.
fn lcg(seed: u64) -> impl FnMut() -> u64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        s >> 33
    }
}

fn sierpinski_carpet(depth: u32) -> Array2<bool> {
    let n = 3usize.pow(depth);
    Array2::from_shape_fn((n, n), |(mut y, mut x)| {
        // A pixel is removed if at some level both base-3 digits are 1.
        for _ in 0..depth {
            if y % 3 == 1 && x % 3 == 1 {
                return false;
            }
            y /= 3;
            x /= 3;
        }
        true
    })
}

/// Vertices of the Koch curve of the given depth from (0, 0) to (len, 0), y pointing up.
fn koch(depth: u32, len: f64) -> Vec<(f64, f64)> {
    let mut pts = vec![(0.0, 0.0), (len, 0.0)];
    for _ in 0..depth {
        let mut next = vec![pts[0]];
        for w in pts.windows(2) {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            let (dx, dy) = ((x1 - x0) / 3.0, (y1 - y0) / 3.0);
            let a = (x0 + dx, y0 + dy);
            let b = (x0 + 2.0 * dx, y0 + 2.0 * dy);
            // Apex: the middle third rotated by +60 degrees.
            let (c, s) = (0.5, 3f64.sqrt() / 2.0);
            let apex = (a.0 + dx * c - dy * s, a.1 + dx * s + dy * c);
            next.extend([a, apex, b, (x1, y1)]);
        }
        pts = next;
    }
    pts
}

fn raster_polyline(pts: &[(f64, f64)], rows: usize, cols: usize) -> Array2<bool> {
    let mut m = Array2::from_elem((rows, cols), false);
    for w in pts.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()) * 4.0).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let x = (x0 + t * (x1 - x0)).round() as usize;
            let y = rows - 1 - (y0 + t * (y1 - y0)).round() as usize;
            m[[y, x]] = true;
        }
    }
    m
}

#[test]
fn filled_image_is_two_and_a_line_is_one() {
    // 192 = 3 * 64 is divisible by every ImageJ size, so the counts are exact powers.
    let filled = Array2::from_elem((192, 192), 7.0f32);
    let opt = BoxOptions {
        threshold: Some(0.0),
        ..BoxOptions::default()
    };
    let d = box_dimension(&filled, &opt).unwrap();
    assert!((d.dimension - 2.0).abs() < 1e-12, "{}", d.dimension);
    assert_eq!(d.fit.r2, 1.0);
    let mut line = Array2::from_elem((192, 192), 10.0f32);
    line.row_mut(100).fill(200.0);
    let d = box_dimension(&line, &BoxOptions::default()).unwrap();
    assert!((d.dimension - 1.0).abs() < 1e-12, "{}", d.dimension);
    assert!((d.foreground_fraction - 1.0 / 192.0).abs() < 1e-12);
    // A diagonal line is also of dimension 1 (within the staircase's discreteness).
    let diag = Array2::from_shape_fn((192, 192), |(y, x)| if y == x { 1.0f32 } else { 0.0 });
    let d = box_dimension(&diag, &BoxOptions::default()).unwrap();
    assert!((d.dimension - 1.0).abs() < 0.03, "{}", d.dimension);
}

#[test]
fn sierpinski_carpet_with_powers_of_three_and_with_imagej_sizes() {
    let carpet = sierpinski_carpet(5);
    let d = box_dimension_of_mask(&carpet, &[3, 9, 27, 81]).unwrap();
    let truth = 8f64.ln() / 3f64.ln();
    assert!((d.dimension - truth).abs() < 0.03, "{}", d.dimension);
    // With boxes aligned to the carpet the counts are exactly 8^(5-k).
    assert_eq!(
        d.counts,
        vec![8usize.pow(4), 8usize.pow(3), 8usize.pow(2), 8]
    );
    // ImageJ's sizes read low on the carpet (documented in the crate): about 1.84.
    let dj = box_dimension_of_mask(&carpet, &semvis_fractal::IMAGEJ_BOX_SIZES).unwrap();
    println!("carpet with ImageJ sizes: {}", dj.dimension);
    assert!(
        dj.dimension < truth - 0.02 && dj.dimension > 1.78,
        "{}",
        dj.dimension
    );
}

#[test]
fn koch_curve() {
    let len = 3f64.powi(7);
    let pts = koch(6, len);
    let rows = (len * 3f64.sqrt() / 6.0).ceil() as usize + 3;
    let mask = raster_polyline(&pts, rows, len as usize + 1);
    let d = box_dimension_of_mask(&mask, &[3, 9, 27, 81, 243]).unwrap();
    println!("Koch: {} (counts {:?})", d.dimension, d.counts);
    assert!(
        (d.dimension - 4f64.ln() / 3f64.ln()).abs() < 0.05,
        "{}",
        d.dimension
    );
}

#[test]
fn box_counts_match_a_naive_count() {
    let mut r = lcg(3);
    let mask = Array2::from_shape_fn((50, 37), |_| r().is_multiple_of(7));
    for s in 1..=20 {
        let mut naive = 0;
        let mut by = 0;
        while by < 50 {
            let mut bx = 0;
            while bx < 37 {
                let mut any = false;
                for y in by..(by + s).min(50) {
                    for x in bx..(bx + s).min(37) {
                        any |= mask[[y, x]];
                    }
                }
                naive += any as usize;
                bx += s;
            }
            by += s;
        }
        assert_eq!(count_boxes(&mask, s), naive, "s = {s}");
    }
}

#[test]
fn otsu_matches_a_brute_force_search() {
    // Grey levels 0..=255 with both ends present, so each level has its own histogram bin.
    let mut r = lcg(9);
    let mut z = Array2::from_shape_fn((40, 30), |(y, _)| {
        // Two overlapping populations.
        let base = if y < 18 { 60 } else { 170 };
        (base + (r() % 70) as i64 - 35) as f32
    });
    z[[0, 0]] = 0.0;
    z[[0, 1]] = 255.0;
    let vals: Vec<f64> = z.iter().map(|&v| v as f64).collect();
    let mut best = (-1.0, 0.0);
    for t in 0..255 {
        let (a, b): (Vec<f64>, Vec<f64>) = vals.iter().partition(|&&v| v <= t as f64);
        if a.is_empty() || b.is_empty() {
            continue;
        }
        let (ma, mb) = (
            a.iter().sum::<f64>() / a.len() as f64,
            b.iter().sum::<f64>() / b.len() as f64,
        );
        let between = a.len() as f64 * b.len() as f64 * (ma - mb).powi(2);
        if between > best.0 + 1e-9 {
            best = (between, a.iter().cloned().fold(f64::MIN, f64::max));
        }
    }
    assert_eq!(otsu_threshold(&z).unwrap(), best.1);
    // The foreground is exactly the bright class; --invert gives the complement.
    let fg = binarize(&z, best.1, false);
    let bg = binarize(&z, best.1, true);
    assert!(fg.iter().zip(bg.iter()).all(|(a, b)| a != b));
    assert!(fg
        .iter()
        .zip(z.iter())
        .all(|(&f, &v)| f == (v as f64 > best.1)));
}

#[test]
fn outline_of_a_square_is_its_border() {
    let mut m = Array2::from_elem((10, 10), false);
    for y in 2..8 {
        for x in 3..9 {
            m[[y, x]] = true;
        }
    }
    let o = outline(&m);
    // A 6 x 6 square has 20 border pixels; the 4 x 4 inside is not outline.
    assert_eq!(o.iter().filter(|&&v| v).count(), 20);
    assert!(!o[[4, 5]] && o[[2, 3]] && o[[7, 8]]);
    // Outline of a filled image: no background inside the image, so nothing to count.
    let full = Array2::from_elem((4, 4), 1.0f32);
    let opt = BoxOptions {
        threshold: Some(0.0),
        outline: true,
        ..BoxOptions::default()
    };
    assert!(matches!(
        box_dimension(&full, &opt),
        Err(FractalError::EmptyForeground { .. })
    ));
}

/// Differential box counting written out cell by cell.
fn naive_dbc_count(z: &Array2<f32>, s: usize) -> f64 {
    let lo = z.iter().fold(f32::INFINITY, |a, &b| a.min(b)) as f64;
    let hi = z.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b)) as f64;
    let m = z.nrows().min(z.ncols()) as f64;
    let h = (hi - lo) * s as f64 / m;
    let mut total = 0.0;
    for cy in 0..z.nrows() / s {
        for cx in 0..z.ncols() / s {
            let cell: Vec<f64> = (0..s * s)
                .map(|i| z[[cy * s + i / s, cx * s + i % s]] as f64 - lo)
                .collect();
            let top = cell.iter().cloned().fold(f64::MIN, f64::max);
            let bottom = cell.iter().cloned().fold(f64::MAX, f64::min);
            let l = (top / h).floor();
            let k = (bottom / h).floor();
            total += l - k + 1.0;
        }
    }
    total
}

#[test]
fn differential_box_counting_matches_the_naive_count_and_orders_roughness() {
    let mut r = lcg(5);
    let z = Array2::from_shape_fn((33, 40), |_| (r() % 1000) as f32 / 10.0);
    let d = differential_box_counting(&z, Some(&[2, 3, 4, 5, 8])).unwrap();
    for (i, &s) in d.sizes.iter().enumerate() {
        assert!(
            (d.counts[i] - naive_dbc_count(&z, s)).abs() < 1e-9,
            "s = {s}"
        );
    }
    // A tilted plane is (close to) a smooth surface: D about 2.
    let plane = Array2::from_shape_fn((128, 128), |(y, x)| (x + y) as f32);
    let dp = differential_box_counting(&plane, None).unwrap();
    println!("DBC plane: {}", dp.dimension);
    assert!((dp.dimension - 2.0).abs() < 0.1, "{}", dp.dimension);
    // Rougher spectral fBm (lower H) has the larger dimension.
    let rough = semvis_image::synth::fbm_surface_spectral(256, 256, 0.2, 4);
    let smooth = semvis_image::synth::fbm_surface_spectral(256, 256, 0.8, 4);
    let (a, b) = (
        differential_box_counting(&rough, None).unwrap().dimension,
        differential_box_counting(&smooth, None).unwrap().dimension,
    );
    println!("DBC spectral fBm: H 0.2 -> {a}, H 0.8 -> {b}");
    assert!(a > b + 0.2 && a < 3.0 && b > 2.0, "{a} {b}");
}

#[test]
fn bad_images_give_clear_errors() {
    let constant = Array2::from_elem((20, 20), 3.0f32);
    let e = box_dimension(&constant, &BoxOptions::default()).unwrap_err();
    assert!(matches!(e, FractalError::Constant { .. }), "{e}");
    assert!(e.to_string().contains("constant"));
    assert!(matches!(
        differential_box_counting(&constant, None),
        Err(FractalError::Constant { .. })
    ));
    let thin = Array2::from_shape_fn((50, 1), |(y, _)| y as f32);
    for e in [
        box_dimension(&thin, &BoxOptions::default()).unwrap_err(),
        differential_box_counting(&thin, None).unwrap_err(),
    ] {
        assert!(matches!(e, FractalError::TooSmall { .. }), "{e}");
        assert!(e.to_string().contains("50 x 1"), "{e}");
    }
    let mut nan = Array2::from_shape_fn((8, 8), |(y, x)| (y * x) as f32);
    nan[[2, 3]] = f32::NAN;
    assert!(matches!(
        box_dimension(&nan, &BoxOptions::default()),
        Err(FractalError::NonFinite { index: 19, .. })
    ));
    // Box sizes all larger than the image.
    let small = Array2::from_shape_fn((10, 10), |(y, x)| (y + x) as f32);
    let opt = BoxOptions {
        sizes: vec![16, 32],
        ..BoxOptions::default()
    };
    assert!(matches!(
        box_dimension(&small, &opt),
        Err(FractalError::InvalidOption(_))
    ));
}

#[test]
fn one_pixel_has_dimension_plus_zero() {
    // One box at every size: the slope is 0, and the dimension must be +0.0 (not -0.0 in JSON).
    let mut m = Array2::from_elem((64, 64), false);
    m[[10, 20]] = true;
    let d = box_dimension_of_mask(&m, &[2, 4, 8, 16]).unwrap();
    assert_eq!(d.counts, vec![1, 1, 1, 1]);
    assert_eq!(d.dimension, 0.0);
    assert!(d.dimension.is_sign_positive(), "{}", d.dimension);
}
