//! Stage 3 of semvis: Hurst exponent and fractal dimensions.

/// The profile of a noise: running sum of its deviations from the mean (the path whose increments
/// the noise is), as DFA integrates its input first.
pub fn profile(noise: &[f64]) -> Vec<f64> {
    let mean = noise.iter().sum::<f64>() / noise.len().max(1) as f64;
    noise
        .iter()
        .scan(0.0, |acc, v| {
            *acc += v - mean;
            Some(*acc)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_of_a_small_noise() {
        // mean 2: deviations -1, 1, -2, 2 -> running sums -1, 0, -2, 0.
        assert_eq!(profile(&[1.0, 3.0, 0.0, 4.0]), [-1.0, 0.0, -2.0, 0.0]);
    }
}
