//! Surface texture on random surfaces whose statistics are known: Gaussian white noise (skewness
//! 0, kurtosis 3) and spectral fBm (PSD slope -(2H + 2)).

use semvis_fractal::ndarray::Array2;
use semvis_fractal::{psd, texture, Levelling, TextureOptions};
use semvis_image::synth::{fbm_surface_spectral, fractional_gaussian_noise};

#[test]
fn gaussian_white_noise_has_skewness_0_and_kurtosis_3() {
    // fGn with H = 0.5 is i.i.d. standard normal; 65,536 heights: the sampling standard errors
    // of skewness and kurtosis are sqrt(6 / n) = 0.0096 and sqrt(24 / n) = 0.019.
    for seed in 0..4 {
        let v = fractional_gaussian_noise(256 * 256, 0.5, seed);
        let z = Array2::from_shape_vec((256, 256), v.iter().map(|&x| x as f32).collect()).unwrap();
        let t = texture(&z, &TextureOptions::default()).unwrap();
        assert!(t.ssk.abs() < 4.0 * 0.0096, "seed {seed}: Ssk {}", t.ssk);
        assert!(
            (t.sku - 3.0).abs() < 4.0 * 0.019,
            "seed {seed}: Sku {}",
            t.sku
        );
        assert!((t.sq - 1.0).abs() < 0.02, "seed {seed}: Sq {}", t.sq);
        // Gaussian: Sa = Sq sqrt(2 / pi).
        let ratio = t.sa / t.sq;
        assert!(
            (ratio - (2.0 / std::f64::consts::PI).sqrt()).abs() < 0.01,
            "{ratio}"
        );
        // White noise is isotropic and uncorrelated: Str near 1, Sal under two pixels.
        assert!(t.str > 0.7 && t.sal < 2.0, "Str {} Sal {}", t.str, t.sal);
    }
}

#[test]
fn the_psd_of_spectral_fbm_falls_as_f_to_the_minus_2h_plus_2() {
    for (hurst, seed) in [(0.3, 1), (0.5, 2), (0.8, 3)] {
        let z = fbm_surface_spectral(512, 512, hurst, seed);
        let p = psd(&z, Levelling::None, 1.0, 1.0).unwrap();
        // Away from the lowest rings (few samples, the field's size) and the corners.
        let fit = p.radial.slope(8.0 / 512.0, 0.25).unwrap();
        let want = -(2.0 * hurst + 2.0);
        assert!(
            (fit.slope - want).abs() < 0.05,
            "H = {hurst}: slope {} vs {want}",
            fit.slope
        );
    }
}
