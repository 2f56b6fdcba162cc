//! What the scale benchmarks (`scale`, `kennedy`) share: the sizes to run and the growth
//! exponent.

/// Least-squares slope of log y against log x: `k` in `y ~ x^k`.
pub fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// Run by `cargo bench` (criterion's `--bench`), not as a test.
pub fn benchmarking() -> bool {
    std::env::args().any(|a| a == "--bench")
}

/// Sizes from the environment variable `var` (`50,200`), else `bench` under `cargo bench`
/// and `test` when `cargo test --all-targets` runs the benchmark once, in debug.
pub fn sizes(var: &str, bench: &[usize], test: &[usize]) -> Vec<usize> {
    std::env::var(var)
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| {
            if benchmarking() {
                bench.to_vec()
            } else {
                test.to_vec()
            }
        })
}
