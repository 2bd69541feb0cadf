//! Statistics every room reports with: the Wilson score interval of a success rate (the
//! campaign's held-out tests, the ablation's rows, the envelope's points, `quadcpg docs wilson`).

/// The Wilson score interval (95%, z = 1.959964) of `successes` out of `n`.
pub fn wilson95(successes: u64, n: u64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let nf = n as f64;
    let p = successes as f64 / nf;
    let z2 = z * z;
    let denom = 1.0 + z2 / nf;
    let center = (p + z2 / (2.0 * nf)) / denom;
    let half = z / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    [(center - half).max(0.0), (center + half).min(1.0)]
}

#[cfg(test)]
mod tests {
    use super::wilson95;

    #[test]
    fn wilson_matches_a_reference_value() {
        // 8 of 10: the Wilson 95% interval is [0.4902, 0.9433] (Newcombe 1998, method 3).
        let [lo, hi] = wilson95(8, 10);
        assert!(
            (lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert_eq!(wilson95(0, 0), [0.0, 1.0]);
        let [lo, _] = wilson95(0, 20);
        assert_eq!(lo, 0.0);
    }
}
