//! Welch estimates against scipy.signal.welch(..., scaling="density") values
//! stored in tests/fixtures/welch_scipy.json (made by scripts/make_welch_fixture.py).

use serde::Deserialize;
use symtrack::spectra::*;

#[derive(Deserialize)]
struct Fixture {
    sample_rate_hz: f64,
    samples: Vec<f64>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    window: String,
    nperseg: usize,
    noverlap: usize,
    detrend: String,
    freq_hz: Vec<f64>,
    psd: Vec<f64>,
}

#[test]
fn matches_scipy_welch_density() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/welch_scipy.json"
    ))
    .unwrap();
    let fx: Fixture = serde_json::from_str(&text).unwrap();
    assert_eq!(fx.cases.len(), 6);
    for c in &fx.cases {
        let window = match c.window.as_str() {
            "hann" => WindowKind::Hann,
            "hamming" => WindowKind::Hamming,
            "blackman" => WindowKind::Blackman,
            "boxcar" => WindowKind::Rectangular,
            w => panic!("unknown window {w}"),
        };
        let detrend = match c.detrend.as_str() {
            "constant" => Detrend::Mean,
            "linear" => Detrend::Linear,
            "none" => Detrend::None,
            d => panic!("unknown detrend {d}"),
        };
        let config = WelchConfig {
            segment_len: c.nperseg,
            overlap_fraction: c.noverlap as f64 / c.nperseg as f64,
            window,
            detrend,
        };
        assert_eq!(
            config.overlap_len(),
            c.noverlap,
            "overlap mapping for {}",
            c.nperseg
        );
        let est = welch(
            &fx.samples,
            fx.sample_rate_hz,
            &config,
            &QualityConfig::default(),
        )
        .unwrap();
        assert_eq!(est.freq_hz.len(), c.freq_hz.len());
        let peak = c.psd.iter().cloned().fold(0.0, f64::max);
        let max_rel = est
            .psd
            .iter()
            .zip(&c.psd)
            .map(|(a, b)| (a - b).abs() / peak)
            .fold(0.0, f64::max);
        eprintln!(
            "{} N={} {}: max |Δ|/peak = {max_rel:.2e}",
            c.window, c.nperseg, c.detrend
        );
        for k in 0..c.psd.len() {
            assert!((est.freq_hz[k] - c.freq_hz[k]).abs() <= 1e-9 * fx.sample_rate_hz);
            // Different FFT algorithms and summation order: observed agreement is
            // ≤ 5e-16 of the peak; 1e-12 leaves room for other FFT code paths
            // while any scaling/window/detrend error (≥ 1e-3) fails. Per bin,
            // 1e-6 relative where the bin is above 1e-6 of the peak (below that,
            // leakage floors are dominated by cancellation in both codes).
            let (a, b) = (est.psd[k], c.psd[k]);
            assert!(
                (a - b).abs() <= 1e-12 * peak,
                "{} N={} k={k}: {a} vs {b}",
                c.window,
                c.nperseg
            );
            if b > 1e-6 * peak {
                assert!(
                    (a / b - 1.0).abs() < 1e-6,
                    "{} N={} k={k}: {a} vs {b}",
                    c.window,
                    c.nperseg
                );
            }
        }
    }
}
