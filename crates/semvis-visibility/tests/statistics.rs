//! Analytic results for visibility graphs of i.i.d. noise, and invariances of the 1D and image
//! graphs.

use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::ivg::{image_visibility_counts, image_visibility_graph, Neighbourhood};
use semvis_visibility::series::{visibility_counts, visibility_graph};
use semvis_visibility::Criterion::{Horizontal, Natural};

#[test]
fn hvg_mean_degree_of_iid_noise_is_four_minus_finite_size_term() {
    // Gap k joins i, i + k iff the two ends are the top two of k + 1 values: probability
    // 2 / (k (k + 1)); summing (n - k) of these gives E[m] = 2 (n - H_n), mean degree 4 - 4 H_n / n.
    let n = 1_000_000usize;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let y: Vec<f64> = (0..n).map(|_| rng.gen()).collect();
    let c = visibility_counts(&y, Horizontal).unwrap();
    let h_n: f64 = (1..=n).map(|k| 1.0 / k as f64).sum();
    let expected = 4.0 - 4.0 * h_n / n as f64;
    let got = c.mean_degree().unwrap();
    assert!(
        (got - expected).abs() < 0.01,
        "mean degree {got}, expected {expected}"
    );
    // Natural visibility sees at least what horizontal visibility sees.
    let nat = visibility_counts(&y[..100_000], Natural).unwrap();
    let hor = visibility_counts(&y[..100_000], Horizontal).unwrap();
    assert!(nat.edges > hor.edges);
}

#[test]
fn ihvg8_interior_mean_degree_of_iid_field_is_sixteen() {
    let n = 512;
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let z = Array2::from_shape_fn((n, n), |_| rng.gen::<f32>());
    let c = image_visibility_counts(&z, Neighbourhood::Eight, Horizontal).unwrap();
    // Interior: the central 256 x 256 pixels. On a half-line with d pixels beyond the node the
    // expected number of visible ones is sum_{k<=d} 2/(k(k+1)) = 2 - 2/(d+1), so the exact
    // expectation of a pixel is 16 minus the 8 finite-size terms.
    let (mut sum, mut expected) = (0.0f64, 0.0f64);
    let mut count = 0usize;
    for r in 128..384 {
        for col in 128..384 {
            sum += c.degrees[r * n + col] as f64;
            let (up, down, left, right) = (r, n - 1 - r, col, n - 1 - col);
            let half_lines = [
                up,
                down,
                left,
                right,
                up.min(left),
                up.min(right),
                down.min(left),
                down.min(right),
            ];
            expected += half_lines
                .iter()
                .map(|&d| 2.0 - 2.0 / (d as f64 + 1.0))
                .sum::<f64>();
            count += 1;
        }
    }
    let (mean, expected) = (sum / count as f64, expected / count as f64);
    assert!((mean - 16.0).abs() < 0.1, "interior mean degree {mean}");
    assert!(
        (mean - expected).abs() < 0.05,
        "interior mean degree {mean}, finite-size expectation {expected}"
    );
}

#[test]
fn increasing_maps_and_planes_on_1d_and_image_graphs() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let y: Vec<f64> = (0..300).map(|_| rng.gen_range(0..10) as f64).collect();
    let nat = visibility_graph(&y, Natural).unwrap();
    let hor = visibility_graph(&y, Horizontal).unwrap();
    assert!(hor.edges().all(|(u, v)| nat.has_edge(u, v)));
    // Any strictly increasing map leaves the HVG unchanged (no arithmetic happens).
    let cubed: Vec<f64> = y.iter().map(|v| v * v * v - 40.0).collect();
    assert_eq!(visibility_graph(&cubed, Horizontal).unwrap(), hor);
    // A line a t + b and a positive scale leave the NVG unchanged.
    let tilted: Vec<f64> = y
        .iter()
        .enumerate()
        .map(|(t, v)| 3.0 * v + 7.0 * t as f64 - 5.0)
        .collect();
    assert_eq!(visibility_graph(&tilted, Natural).unwrap(), nat);
    // The same on an image.
    let z = Array2::from_shape_fn((20, 23), |_| rng.gen_range(0..6) as f32);
    for nb in [Neighbourhood::Four, Neighbourhood::Eight] {
        let ih = image_visibility_graph(&z, nb, Horizontal).unwrap();
        let iv = image_visibility_graph(&z, nb, Natural).unwrap();
        assert!(ih.edges().all(|(u, v)| iv.has_edge(u, v)));
        let mapped = z.mapv(|v| (v as f64).exp() as f32);
        assert_eq!(image_visibility_graph(&mapped, nb, Horizontal).unwrap(), ih);
        let plane = Array2::from_shape_fn(z.dim(), |(r, c)| {
            2.0 * z[[r, c]] + 3.0 * c as f32 - 4.0 * r as f32 + 1.0
        });
        assert_eq!(image_visibility_graph(&plane, nb, Natural).unwrap(), iv);
        // Each row of the IVG is the 1D graph of that row.
        let row: Vec<f64> = (0..23).map(|c| z[[5, c]] as f64).collect();
        let g1 = visibility_graph(&row, Natural).unwrap();
        for (i, j) in g1.edges() {
            assert!(iv.has_edge(5 * 23 + i, 5 * 23 + j));
        }
    }
}
