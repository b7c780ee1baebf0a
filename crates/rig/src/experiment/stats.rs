//! The statistics of `table_hw.md`: Wilson intervals, Fisher's exact
//! test, and the paper's hardware values.

/// 95 % Wilson score interval of `s` successes in `n` (fractions).
pub fn wilson(s: u32, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (n, p, z) = (
        f64::from(n),
        f64::from(s) / f64::from(n),
        1.959_963_984_540_054,
    );
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((c - h).max(0.0), (c + h).min(1.0))
}

fn ln_choose(n: u32, k: u32) -> f64 {
    let lf = |m: u32| (1..=m).map(|i| f64::from(i).ln()).sum::<f64>();
    lf(n) - lf(k) - lf(n - k)
}

/// Fisher's exact test, two-sided: successes `a` of `n1` against `b` of `n2`.
/// The p-value sums the probabilities (hypergeometric) of every table with
/// the same margins that is no more likely than the observed one.
pub fn fisher_exact(a: u32, n1: u32, b: u32, n2: u32) -> f64 {
    let s = a + b;
    let n = n1 + n2;
    let p = |x: u32| (ln_choose(n1, x) + ln_choose(n2, s - x) - ln_choose(n, s)).exp();
    let lo = s.saturating_sub(n2);
    let hi = s.min(n1);
    let observed = p(a);
    let total: f64 = (lo..=hi)
        .map(p)
        .filter(|&q| q <= observed * (1.0 + 1e-7))
        .sum();
    total.min(1.0)
}

/// The paper's hardware success rate for k (percent), where Table 1 has one.
pub fn paper_percent(k: f64) -> Option<f64> {
    if k == 29.0 {
        Some(60.0)
    } else if k == 0.0 {
        Some(0.0)
    } else {
        None
    }
}
