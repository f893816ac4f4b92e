//! Hurst estimators: accuracy on exact fGn, fBm surfaces, naive references, noise/path, bad input.

use ndarray::Array2;
use semvis_fractal::hurst::{
    anis_lloyd_expected_rs, calibrate_rs, dfa_fluctuation, rs_curve, variogram_at,
};
use semvis_fractal::{
    dfa, estimate, increments, profile, rescaled_range, surface_hurst, variogram, DfaOptions,
    Estimator, FractalError, HurstOptions, Order, RsOptions, SeriesKind, VariogramOptions,
};
use semvis_image::synth::{fbm_surface, fractional_brownian_motion, fractional_gaussian_noise};

const HURSTS: [f64; 6] = [0.2, 0.4, 0.5, 0.6, 0.8, 0.9];

#[test]
fn ten_seed_study_on_exact_fgn_of_2_pow_16() {
    // The numbers quoted in the crate docs (examples/hurst_study.rs prints them).
    for h in HURSTS {
        let reports: Vec<_> = (0..10u64)
            .map(|seed| {
                let x = fractional_gaussian_noise(1 << 16, h, seed);
                estimate(&x, SeriesKind::Noise, &HurstOptions::default()).unwrap()
            })
            .collect();
        let mean = |f: &dyn Fn(&semvis_fractal::HurstReport) -> f64| {
            reports.iter().map(f).sum::<f64>() / reports.len() as f64
        };
        let rs = mean(&|r| r.rs.hurst);
        let dfa = mean(&|r| r.dfa.hurst);
        let alp = mean(&|r| r.rs.hurst_anis_lloyd);
        assert!((rs - h).abs() < 0.05, "R/S mean at H={h}: {rs}");
        assert!((dfa - h).abs() < 0.03, "DFA mean at H={h}: {dfa}");
        for r in &reports {
            assert!(
                (r.rs.hurst - h).abs() < 0.05,
                "R/S at H={h}: {}",
                r.rs.hurst
            );
            assert!(
                (r.dfa.hurst - h).abs() < 0.03,
                "DFA at H={h}: {}",
                r.dfa.hurst
            );
            assert!(r.rs.calibrated_in_range);
            assert!(r.rs.fit.r2 > 0.95 && r.dfa.fit.r2 > 0.95);
        }
        if h == 0.9 {
            // The Anis-Lloyd-Peters correction alone stays far below at high H; calibration fixes it.
            assert!(alp < 0.86, "ALP at 0.9: {alp}");
            assert!((rs - h).abs() < (alp - h).abs() / 3.0);
        }
    }
}

#[test]
fn fbm_surfaces_as_paths_recover_h_and_d3() {
    for h in [0.3, 0.7] {
        let z = fbm_surface(128, 512, h, 21);
        for est in [Estimator::Rs, Estimator::Dfa, Estimator::Variogram] {
            let s = surface_hurst(
                &z,
                SeriesKind::Path,
                Order::Rows,
                est,
                &HurstOptions::default(),
            )
            .unwrap();
            assert!((s.hurst - h).abs() < 0.05, "H={h} {est:?}: {}", s.hurst);
            assert!((s.d3 - (3.0 - h)).abs() < 0.05);
            assert_eq!(s.d3, 3.0 - s.hurst);
        }
        let s = surface_hurst(
            &z,
            SeriesKind::Path,
            Order::Rows,
            Estimator::Rs,
            &HurstOptions::default(),
        )
        .unwrap();
        let rows = s.rows.as_ref().unwrap();
        // Rows of one path joined again are the path itself: same series as the 1D estimator's.
        let path = fractional_brownian_motion(128 * 512, h, 21);
        let direct = estimate(&path, SeriesKind::Path, &HurstOptions::default()).unwrap();
        assert!((rows.concatenated.rs.hurst - direct.rs.hurst).abs() < 1e-6);
        // The per-row mean works on 511 increments per row: noisier but near H.
        let per = rows.per_line.as_ref().unwrap();
        assert_eq!(per.lines_used, 128);
        assert!(
            (per.hurst_variogram - h).abs() < 0.08,
            "{}",
            per.hurst_variogram
        );
        assert!(s.columns.is_none());
    }
}

#[test]
fn both_orders_average_the_directions() {
    let z = fbm_surface(64, 256, 0.5, 2);
    let opt = HurstOptions::default();
    let both = surface_hurst(&z, SeriesKind::Path, Order::Both, Estimator::Dfa, &opt).unwrap();
    let r = both.rows.as_ref().unwrap().concatenated.dfa.hurst;
    let c = both.columns.as_ref().unwrap().concatenated.dfa.hurst;
    assert!((both.hurst - (r + c) / 2.0).abs() < 1e-12);
    let cols = surface_hurst(&z, SeriesKind::Path, Order::Columns, Estimator::Dfa, &opt).unwrap();
    assert_eq!(cols.hurst, c);
    // Column-major joining: the transposed surface's rows.
    let t: Array2<f32> = z.t().to_owned();
    let rows_t = surface_hurst(&t, SeriesKind::Path, Order::Rows, Estimator::Dfa, &opt).unwrap();
    assert!((rows_t.hurst - c).abs() < 1e-12);
}

#[test]
fn a_path_read_as_noise_drifts_as_documented() {
    // Fed the path instead of the noise, DFA reads about H + 1 and raw R/S about 1.
    let b = fractional_brownian_motion(1 << 14, 0.5, 8);
    let d = dfa(&b, &DfaOptions::default()).unwrap();
    assert!((d.hurst - 1.5).abs() < 0.1, "{}", d.hurst);
    let r = rescaled_range(&b, &RsOptions::default()).unwrap();
    assert!(r.hurst_raw > 0.9, "{}", r.hurst_raw);
    // Read as a path it gives H again.
    let p = estimate(&b, SeriesKind::Path, &HurstOptions::default()).unwrap();
    assert!((p.dfa.hurst - 0.5).abs() < 0.05 && (p.variogram.hurst - 0.5).abs() < 0.05);
}

/// R/S of every window of size n, written out from the definition.
fn naive_rs(x: &[f64], n: usize) -> f64 {
    let mut vals = Vec::new();
    for w in 0..x.len() / n {
        let seg = &x[w * n..(w + 1) * n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        let mut y = vec![0.0; n + 1];
        for k in 1..=n {
            y[k] = y[k - 1] + seg[k - 1] - mean;
        }
        let r =
            y.iter().cloned().fold(f64::MIN, f64::max) - y.iter().cloned().fold(f64::MAX, f64::min);
        let s = (seg.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64).sqrt();
        vals.push(r / s);
    }
    vals.iter().sum::<f64>() / vals.len() as f64
}

/// Slope of the least-squares line by the textbook formula.
fn naive_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (sx, sy) = (x.iter().sum::<f64>(), y.iter().sum::<f64>());
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    let sxx: f64 = x.iter().map(|a| a * a).sum();
    (n * sxy - sx * sy) / (n * sxx - sx * sx)
}

#[test]
fn rescaled_range_matches_the_naive_formulas() {
    let x = fractional_gaussian_noise(1000, 0.35, 4);
    let windows = [8, 16, 32, 64, 128, 256];
    let curve = rs_curve(&x, &windows);
    for &(n, v) in &curve {
        assert!((v - naive_rs(&x, n)).abs() < 1e-9, "n = {n}");
    }
    let est = rescaled_range(
        &x,
        &RsOptions {
            min_window: 8,
            max_window: None,
        },
    )
    .unwrap();
    // Default max window: a quarter of 1000 -> 128 (power of two below 250).
    let used = [8usize, 16, 32, 64, 128];
    let lx: Vec<f64> = used.iter().map(|&n| (n as f64).ln()).collect();
    let ly: Vec<f64> = used.iter().map(|&n| naive_rs(&x, n).ln()).collect();
    assert!((est.hurst_raw - naive_slope(&lx, &ly)).abs() < 1e-9);
    let lc: Vec<f64> = used
        .iter()
        .map(|&n| naive_rs(&x, n).ln() - anis_lloyd_expected_rs(n).ln())
        .collect();
    assert!((est.hurst_anis_lloyd - (0.5 + naive_slope(&lx, &lc))).abs() < 1e-9);
    assert_eq!(est.fit.log_scale, lx);
    assert_eq!(calibrate_rs(est.hurst_raw, &used).0, est.hurst);
}

#[test]
fn anis_lloyd_by_hand() {
    // n = 2: (1.5/2) Gamma(1/2) / (sqrt(pi) Gamma(1)) * sqrt(1) = 0.75.
    assert!((anis_lloyd_expected_rs(2) - 0.75).abs() < 1e-12);
    // n = 3: (2.5/3) Gamma(1) / (sqrt(pi) Gamma(3/2)) (sqrt 2 + sqrt 1/2) = (5/6)(2/pi)(3/sqrt 2).
    let pi = std::f64::consts::PI;
    assert!((anis_lloyd_expected_rs(3) - 5.0 / 6.0 * 2.0 / pi * 3.0 / 2f64.sqrt()).abs() < 1e-12);
    // Large n: Anis-Lloyd's approximation 1 / sqrt(n pi / 2) of the gamma ratio term.
    let n = 2000usize;
    let sum: f64 = (1..n).map(|i| ((n - i) as f64 / i as f64).sqrt()).sum();
    let approx = (n as f64 - 0.5) / n as f64 / (n as f64 * pi / 2.0).sqrt() * sum;
    assert!((anis_lloyd_expected_rs(n) / approx - 1.0).abs() < 1e-3);
}

#[test]
fn calibration_is_monotone_and_reproduces_its_table() {
    // The raw slope an H would give rises with H for every usual set of windows, so the inversion
    // is well defined; and mapping the slope of white-noise-like raw values gives back increasing H.
    for top in 6..=15u32 {
        let windows: Vec<usize> = (4..=top).map(|k| 1usize << k).collect();
        let hs: Vec<f64> = (0..40)
            .map(|i| calibrate_rs(0.05 + i as f64 * 0.025, &windows).0)
            .collect();
        assert!(hs.windows(2).all(|w| w[1] > w[0]), "windows up to 2^{top}");
    }
}

/// F(s) of DFA-1 from the definition: explicit profile, forward and backward segments, a line by
/// the normal equations in each.
fn naive_dfa(x: &[f64], s: usize) -> f64 {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut y = Vec::with_capacity(n);
    let mut acc = 0.0;
    for v in x {
        acc += v - mean;
        y.push(acc);
    }
    let k = n / s;
    let mut starts: Vec<usize> = (0..k).map(|i| i * s).collect();
    starts.extend((0..k).map(|i| n - (i + 1) * s));
    let mut total = 0.0;
    for &a in &starts {
        let (mut st, mut stt, mut sy, mut sty) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..s {
            let t = i as f64;
            st += t;
            stt += t * t;
            sy += y[a + i];
            sty += t * y[a + i];
        }
        let sf = s as f64;
        let b = (sf * sty - st * sy) / (sf * stt - st * st);
        let c = (sy - b * st) / sf;
        for i in 0..s {
            total += (y[a + i] - c - b * i as f64).powi(2);
        }
    }
    (total / (2 * k * s) as f64).sqrt()
}

#[test]
fn dfa_matches_the_naive_formulas() {
    let x = fractional_gaussian_noise(1000, 0.7, 5);
    let y = profile(&x);
    for s in [4, 7, 16, 33, 100, 250] {
        let f = dfa_fluctuation(&y, s);
        assert!((f - naive_dfa(&x, s)).abs() < 1e-9 * f.max(1.0), "s = {s}");
    }
    let est = dfa(&x, &DfaOptions::default()).unwrap();
    let scales = [16usize, 23, 32, 45, 64, 91, 128, 181];
    let lx: Vec<f64> = scales.iter().map(|&s| (s as f64).ln()).collect();
    let ly: Vec<f64> = scales.iter().map(|&s| naive_dfa(&x, s).ln()).collect();
    assert_eq!(est.fit.log_scale, lx);
    assert!((est.hurst - naive_slope(&lx, &ly)).abs() < 1e-9);
}

#[test]
fn variogram_matches_the_naive_formula() {
    let b = fractional_brownian_motion(700, 0.6, 6);
    for k in [1, 2, 5, 64] {
        let mut s = 0.0;
        for t in 0..700 - k {
            s += (b[t + k] - b[t]) * (b[t + k] - b[t]);
        }
        assert!((variogram_at(&b, k) - s / (700 - k) as f64).abs() < 1e-9);
    }
    let est = variogram(&b, &VariogramOptions::default()).unwrap();
    // 700 / 16 = 43 -> lags 1, 2, 4, 8, 16, 32.
    let lags = [1usize, 2, 4, 8, 16, 32];
    let lx: Vec<f64> = lags.iter().map(|&k| (k as f64).ln()).collect();
    let ly: Vec<f64> = lags.iter().map(|&k| variogram_at(&b, k).ln()).collect();
    assert!((est.hurst - naive_slope(&lx, &ly) / 2.0).abs() < 1e-12);
    // A straight line is of H = 1 exactly: V(k) = k^2.
    let line: Vec<f64> = (0..100).map(|t| t as f64).collect();
    assert!(
        (variogram(&line, &VariogramOptions::default())
            .unwrap()
            .hurst
            - 1.0)
            .abs()
            < 1e-12
    );
    assert_eq!(increments(&[1.0, 4.0, 2.0]), vec![3.0, -2.0]);
}

#[test]
fn bad_series_and_surfaces_give_clear_errors() {
    let opt = HurstOptions::default();
    let short = fractional_gaussian_noise(200, 0.5, 1);
    let e = rescaled_range(&short, &RsOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            FractalError::TooShort {
                len: 200,
                min: 256,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("too short"));
    assert!(matches!(
        dfa(&short[..40], &DfaOptions::default()),
        Err(FractalError::TooShort { .. })
    ));
    assert!(matches!(
        variogram(&short[..20], &VariogramOptions::default()),
        Err(FractalError::TooShort { .. })
    ));
    let constant = vec![2.5; 5000];
    for e in [
        estimate(&constant, SeriesKind::Noise, &opt).unwrap_err(),
        rescaled_range(&constant, &RsOptions::default()).unwrap_err(),
        dfa(&constant, &DfaOptions::default()).unwrap_err(),
    ] {
        assert!(matches!(e, FractalError::Constant { .. }), "{e}");
    }
    let mut nan = fractional_gaussian_noise(5000, 0.5, 1);
    nan[17] = f64::NAN;
    assert!(matches!(
        estimate(&nan, SeriesKind::Noise, &opt),
        Err(FractalError::NonFinite { index: 17, .. })
    ));
    let flat = Array2::from_elem((50, 50), 1.0f32);
    assert!(matches!(
        surface_hurst(&flat, SeriesKind::Noise, Order::Rows, Estimator::Rs, &opt),
        Err(FractalError::Constant { .. })
    ));
    let thin = Array2::from_shape_fn((4000, 1), |(y, _)| (y % 7) as f32);
    let e = surface_hurst(&thin, SeriesKind::Noise, Order::Rows, Estimator::Rs, &opt).unwrap_err();
    assert!(matches!(e, FractalError::TooSmall { .. }), "{e}");
    // Rows too short for the per-row estimates: the joined series still works, the per-row mean is
    // absent with a reason rather than NaN.
    let z = fbm_surface(400, 20, 0.5, 3);
    let s = surface_hurst(&z, SeriesKind::Path, Order::Rows, Estimator::Rs, &opt).unwrap();
    let rows = s.rows.unwrap();
    assert!(rows.per_line.is_none());
    assert!(rows.per_line_error.unwrap().contains("too short"));
    assert!(s.hurst.is_finite());
    // Rows of 192 values (191 increments) are long enough with the per-line options (windows from 8).
    let z = fbm_surface(64, 192, 0.5, 3);
    let s = surface_hurst(&z, SeriesKind::Path, Order::Rows, Estimator::Rs, &opt).unwrap();
    let per = s.rows.unwrap().per_line.unwrap();
    assert_eq!((per.lines_used, per.lines_skipped), (64, 0));
    assert!((per.hurst_dfa - 0.5).abs() < 0.1, "{}", per.hurst_dfa);
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let z = fbm_surface(96, 700, 0.6, 12);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let s = surface_hurst(
                    &z,
                    SeriesKind::Noise,
                    Order::Both,
                    Estimator::Rs,
                    &HurstOptions::default(),
                )
                .unwrap();
                let b = semvis_fractal::box_dimension(&z, &Default::default()).unwrap();
                let d = semvis_fractal::differential_box_counting(&z, None).unwrap();
                (s, b, d)
            })
    };
    let one = run(1);
    for threads in [2, 3, 7] {
        assert!(run(threads) == one, "{threads} threads differ from 1");
    }
}
