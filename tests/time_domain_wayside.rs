//! The fixed-sensor side of the simulator: pass windows from the axles' times at a sensor
//! and `sensor_welch_ensemble`, the function a χ² check against the wayside (pass-by)
//! prediction will use.
//!
//! Evidence: plumbing (window arithmetic against the train geometry; the ensemble function
//! against `simulate` + `welch` called directly), plus one physical check: at a mid-span
//! sensor the pass window holds the quasi-static pulses, so its acceleration power
//! exceeds that of an equal stretch before the train arrives.
mod common;

use common::*;
use symtrack::simulation::time_domain::*;
use symtrack::spectra::{QualityConfig, WelchConfig, welch};

fn setup() -> (symtrack::model::track::Track, Train, TimeDomainConfig) {
    let t = paper_track(PAPER_SPACING_M, false);
    let train = Train::uniform(metro_vehicle(), 1, 19.0, Some(70e3));
    let mut cfg = TimeDomainConfig::new(
        20.0,
        HertzSpec::Linearised {
            stiffness_n_per_m: HERTZ_N_PER_M,
            at_load_n: 70e3,
        },
    );
    cfg.sensors = vec![SensorPoint {
        id: "mid".into(),
        position_m: 0.5 * PAPER_SPACING_M,
    }];
    cfg.irregularity = Some(aar5());
    cfg.max_freq_hz = 500.0;
    cfg.sample_rate_hz = 2560.0;
    cfg.contact_law = ContactLaw::Linearised;
    // 8 m of settling + 0.5 s of window either side at 20 m/s.
    let cfg = cfg.passing(&train, 18.0, 18.0);
    (t, train, cfg)
}

/// Axle times: the paper car's wheels span 2(a + b) = 14.8 m, so at 20 m/s the last axle
/// is over the sensor 0.740 s after the first, which arrives 18 m / 20 m/s = 0.9 s after
/// the start (exact to round-off, 1e-12 s). The window ±0.5 s spans 1.74 s of samples (±1
/// sample). Ensemble: two seeds give exactly the Welch estimates of `simulate` + `welch`
/// over that window (bit for bit: the same deterministic computation). Errors for an
/// unknown sensor and a window outside the run.
#[test]
fn pass_window_and_ensemble_estimates() {
    let (t, train, cfg) = setup();
    let r = simulate(
        &t,
        &train,
        &TimeDomainConfig {
            seed: 5,
            ..cfg.clone()
        },
    )
    .unwrap();
    let (first, last) = r.axle_times_s(cfg.sensors[0].position_m).unwrap();
    assert!((first - 0.9).abs() < 1e-12, "{first}");
    assert!((last - first - 14.8 / 20.0).abs() < 1e-12, "{last}");
    let w = PassWindow {
        before_s: 0.5,
        after_s: 0.5,
    };
    let range = r.pass_window_samples(0, w).unwrap();
    let len_s = range.len() as f64 / r.sample_rate_hz;
    assert!((len_s - 1.74).abs() <= 1.0 / 2560.0, "{len_s}");

    let wc = WelchConfig {
        segment_len: 1024,
        ..WelchConfig::default()
    };
    let q = QualityConfig::default();
    let est = sensor_welch_ensemble(&t, &train, &cfg, &[5, 6], "mid", w, &wc, &q, 2).unwrap();
    assert_eq!(est.len(), 2);
    let direct = welch(
        &r.sensors[0].acceleration_m_s2[range.clone()],
        r.sample_rate_hz,
        &wc,
        &q,
    )
    .unwrap();
    assert_eq!(est[0].psd, direct.psd);
    assert_ne!(est[1].psd, direct.psd, "seed 6 is another realisation");

    // Before the train: the same length ending 0.05 s before the window opens carries only
    // the far field of the approaching wheels; the pass window is far stronger (the
    // quasi-static pulses alone are ~1e-4 m at 20 m/s over ~0.1 s).
    let a = &r.sensors[0].acceleration_m_s2;
    let ms = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
    let n_quiet = (0.3 * r.sample_rate_hz) as usize;
    let quiet_end = range.start - (0.05 * r.sample_rate_hz) as usize;
    let quiet = ms(&a[quiet_end - n_quiet..quiet_end]);
    let pass = ms(&a[range.clone()]);
    assert!(pass > 10.0 * quiet, "{pass} vs {quiet}");

    assert!(sensor_welch_ensemble(&t, &train, &cfg, &[1], "nope", w, &wc, &q, 1).is_err());
    let too_wide = PassWindow {
        before_s: 5.0,
        after_s: 0.0,
    };
    assert!(r.pass_window_samples(0, too_wide).is_err());
    assert!(r.pass_window_samples(3, w).is_err());
}
