//! Whole trains at a fixed wayside sensor (`predict::wayside::{Consist, PreparedTrain,
//! predict_train}`): a one-car train against the single-vehicle prediction, the n×n coupled
//! solve against the 4×4 condensed one, far-apart cars against independent single-car
//! predictions, and the consist of a `TrainPassage`.

use symtrack::msgs::TrainPassage;
use symtrack::predict::wayside::{
    self, Consist, PreparedSensor, PreparedTrain, SensorSettings, WaysideSensor, WaysideSettings,
};
use symtrack::predict::{EngineInputs, FrequencyGrid, PreparedTrack};
use symtrack::spectra::WelchConfig;

fn paper_inputs() -> EngineInputs {
    let p = symtrack::config::load("config/paper.yaml".as_ref(), &[]).unwrap();
    p.build(None)
}

fn sensor(frac: f64) -> WaysideSensor {
    WaysideSensor {
        id: "rail_z_test".into(),
        chainage_m: 1000.0,
        span_fraction: frac,
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// N = 1 reproduces the single-vehicle prediction **bit for bit** (regression/plumbing: the
/// one-car train takes its contact forces from the same condensed 4×4 solve and runs the
/// same operations in the same order): the whole JSON output (serde_json writes the
/// shortest round-trip form, so equal text is equal bits), the quasi-static record and the
/// evolutionary map compared as bit patterns, with the sleeper-passing lines on, at two
/// speeds and both ways of preparing the train.
#[test]
fn one_car_train_is_bitwise_the_single_vehicle_prediction() {
    let inputs = paper_inputs();
    let grid = FrequencyGrid {
        fmin_hz: 5.0,
        fmax_hz: 1000.0,
        points: 300,
        log: true,
    };
    let ps = PreparedSensor::new(
        &inputs.track,
        &sensor(0.5),
        &grid,
        &SensorSettings::default(),
    )
    .unwrap();
    let pt = PreparedTrack::new(&inputs, &grid).unwrap();
    let single = Consist::single();
    let trains = [
        PreparedTrain::new(&inputs, &single, &grid).unwrap(),
        PreparedTrain::from_track(&pt, &inputs, &single).unwrap(),
    ];
    let set = WaysideSettings::new(12_800.0);
    for v in [80.0 / 3.6, 160.0 / 3.6] {
        let a = wayside::predict(&pt, &ps, &inputs, v, &set).unwrap();
        assert!(!a.lines.is_empty());
        for tr in &trains {
            let b = wayside::predict_train(tr, &ps, &inputs, v, &set).unwrap();
            assert_eq!(
                serde_json::to_string(&a).unwrap(),
                serde_json::to_string(&b).unwrap()
            );
            assert_eq!(
                bits(&a.quasi_static_accel_mps2),
                bits(&b.quasi_static_accel_mps2)
            );
            assert_eq!(bits(&a.evolutionary.psd), bits(&b.evolutionary.psd));
        }
    }
}

/// The general n×n coupled solve (`CoupledTrain`, nalgebra LU on the assembled matrix, rail
/// receptance from a chain through the four contacts only) against the 4×4 condensed solve
/// of the single vehicle (own elimination, receptance chain also through the sensor point),
/// for one car: contact-force matrices within 1e-9 of the largest entry at every frequency
/// (different elimination order and chain nodes, round-off only; conditioning of the
/// coupled matrix ≲ 1e3 on this track). Evidence: a second implementation of the same
/// equations (limit case N = 1).
#[test]
fn n_wheel_solve_at_one_car_matches_the_condensed_solve() {
    let inputs = paper_inputs();
    let grid = FrequencyGrid {
        fmin_hz: 0.5,
        fmax_hz: 2000.0,
        points: 200,
        log: true,
    };
    let pt = PreparedTrack::new(&inputs, &grid).unwrap();
    let a = PreparedTrain::from_track(&pt, &inputs, &Consist::single()).unwrap();
    let b = PreparedTrain::new_coupled(&inputs, &Consist::single(), &grid).unwrap();
    let mut worst = 0.0f64;
    for f in 0..grid.points {
        let (ta, tb) = (a.contact_force_matrix(f), b.contact_force_matrix(f));
        let peak = ta.iter().map(|z| z.norm()).fold(0.0, f64::max);
        for (x, y) in ta.iter().zip(tb) {
            worst = worst.max((x - y).norm() / peak);
        }
    }
    eprintln!("n×n vs 4×4 at N = 1: {worst:.2e} of the largest entry");
    assert!(worst < 1e-9, "{worst:e}");
}

/// Cars far apart reproduce independent vehicles. Two cars 470 spans (201 m) apart at
/// v = 50·l per second (77 km/h): the rail between them has decayed far below the 60 dB
/// truncation, every Welch segment (0.4 s = 8.6 m) sees at most one car, and the spacing is
/// a whole number of spans (same frozen support phase), of Welch hops (10 spans per hop) and
/// of evolutionary grid steps. "Independent" then means, for the expected Welch estimate
/// over the whole interval: it is the **sum** of the single-car predictions of each car
/// over the same interval (each car's interval widened by the other's distance, so both use
/// the same samples and segments) — bin by bin for the random and the deterministic part,
/// and band by band. Tolerance 1e-5 relative: the table and stencils are f32 (6e-8 per
/// operation, accumulated over ≲ 100 terms), the contact forces of car 2 carry its time-lag
/// phase before the f32 rounding; the rail coupling across 186 m is below 1e-12.
///
/// Not independent: both cars roll over the same rail patch at the sensor, so the scatter
/// of their contributions is fully correlated and the band EDOF of the train stays near that
/// of one car (asserted within [0.98, 1.5]× — clearly below the 2× two independent passages
/// would give; an excess above 1× can come only from the deterministic cross term, which
/// adds per segment instead of coherently).
#[test]
fn cars_far_apart_sum_to_independent_vehicles() {
    let inputs = paper_inputs();
    let l = inputs.track.spacing_m;
    let grid = FrequencyGrid {
        fmin_hz: 80.0,
        fmax_hz: 450.0,
        points: 1481,
        log: false,
    };
    let ps = PreparedSensor::new(
        &inputs.track,
        &sensor(0.5),
        &grid,
        &SensorSettings::default(),
    )
    .unwrap();
    let pt = PreparedTrack::new(&inputs, &grid).unwrap();
    let v = 50.0 * l;
    let s = 470.0 * l;
    let fs = 2560.0;
    let mut set = WaysideSettings::new(fs);
    set.welch = WelchConfig {
        segment_len: 1024,
        ..WelchConfig::default()
    };
    set.band_range_hz = (110.0, 360.0);
    let train = PreparedTrain::new(&inputs, &Consist::uniform(2, s), &grid).unwrap();
    let whole = wayside::predict_train(&train, &ps, &inputs, v, &set).unwrap();
    let cars: Vec<_> = (0..2)
        .map(|c| {
            let mut sc = set.clone();
            sc.interval.lead_m += c as f64 * s;
            sc.interval.trail_m += (1 - c) as f64 * s;
            wayside::predict(&pt, &ps, &inputs, v, &sc).unwrap()
        })
        .collect();
    for c in &cars {
        assert_eq!(c.interval.samples, whole.interval.samples);
        assert_eq!(c.interval.segments, whole.interval.segments);
    }
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
    let b = &whole.bins;
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..b.freq_hz.len() {
        let r = cars[0].bins.random_psd[k] + cars[1].bins.random_psd[k];
        if r.is_finite() && r > 0.0 {
            worst.0 = worst.0.max(rel(b.random_psd[k], r));
        }
        let d = cars[0].bins.deterministic_psd[k] + cars[1].bins.deterministic_psd[k];
        if d > 1e-9 * b.deterministic_psd.iter().cloned().fold(0.0, f64::max) {
            worst.1 = worst.1.max(rel(b.deterministic_psd[k], d));
        }
    }
    eprintln!(
        "bins: random within {:.2e}, deterministic within {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-5 && worst.1 < 1e-5, "{worst:?}");
    assert_eq!(whole.bands.len(), 5);
    for (i, band) in whole.bands.iter().enumerate() {
        let (a, c) = (&cars[0].bands[i], &cars[1].bands[i]);
        let e_r = rel(
            band.random_mean_square,
            a.random_mean_square + c.random_mean_square,
        );
        let e_d = rel(
            band.deterministic_mean_square,
            a.deterministic_mean_square + c.deterministic_mean_square,
        );
        eprintln!(
            "{} Hz: random {e_r:.1e}, deterministic {e_d:.1e}; EDOF train {:.2}, car 1 {:.2}, car 2 {:.2}",
            band.label, band.edof, a.edof, c.edof
        );
        assert!(e_r < 1e-5 && e_d < 1e-5, "{}: {e_r:e} {e_d:e}", band.label);
        assert!(
            (0.98..=1.5).contains(&(band.edof / a.edof)),
            "{}: EDOF {} vs one car {}",
            band.label,
            band.edof,
            a.edof
        );
    }
}

/// The consist of a `TrainPassage`: 4 axles per car, each wheel (one rail) carrying half its
/// axle's load, the car spacing from the configuration; no axle loads → the configured
/// consist; a count not a multiple of 4, a foreign vehicle type or a bad load → an error
/// naming the field (plumbing).
#[test]
fn consist_from_train_passage() {
    let inputs = paper_inputs();
    let configured = Consist {
        vehicle_type: "metro".into(),
        ..Consist::uniform(1, 19.0)
    };
    let mut msg = TrainPassage {
        vehicle_type: "metro".into(),
        axle_loads_n: vec![140e3; 8],
        ..TrainPassage::default()
    };
    let c = Consist::from_passage(&msg, &configured).unwrap();
    assert_eq!(c.cars, 2);
    assert_eq!(c.car_spacing_m, 19.0);
    assert_eq!(c.wheel_loads_n, Some(vec![70e3; 8]));
    c.validate(&inputs.vehicle).unwrap();
    let lags = c.wheel_lags_m(&inputs.vehicle);
    assert_eq!(lags.len(), 8);
    assert!((lags[4] - 19.0).abs() < 1e-12 && lags[0] == 0.0);
    msg.axle_loads_n.clear();
    assert_eq!(
        Consist::from_passage(&msg, &configured).unwrap(),
        configured
    );
    msg.axle_loads_n = vec![140e3; 7];
    let e = Consist::from_passage(&msg, &configured).unwrap_err();
    assert!(e.to_string().contains("axle_loads_n"), "{e}");
    msg.axle_loads_n = vec![140e3; 4];
    msg.vehicle_type = "tram".into();
    let e = Consist::from_passage(&msg, &configured).unwrap_err();
    assert!(e.to_string().contains("vehicle_type"), "{e}");
    msg.vehicle_type.clear();
    msg.axle_loads_n = vec![140e3, f64::NAN, 1.0, 1.0];
    let c = Consist::from_passage(&msg, &configured).unwrap();
    let e = c.validate(&inputs.vehicle).unwrap_err();
    assert!(e.to_string().contains("wheel_loads_n"), "{e}");
    let e = Consist::uniform(2, 5.0)
        .validate(&inputs.vehicle)
        .unwrap_err();
    assert!(e.to_string().contains("car_spacing_m"), "{e}");
}

/// The fast numerics of the pass-by prediction against the straightforward forms kept in
/// `wayside::reference` (a naive reference implementation of the same equations), for a
/// 4-car train and for one car, at 80 and 160 km/h, on a grid where the bands up to ≈ 170 Hz
/// take the exact band statistics and the higher ones the envelope fallback:
/// * the evolutionary map, the random part's per-bin expectations and the quasi-static
///   record **bit for bit** (same IEEE operations in the same order: the stencil sums only
///   read the table through contiguous sub-rows, the segment weights skip grid times where
///   they are zero);
/// * the deterministic record: the fast form rotates each line's phase e^{iωt} from sample
///   to sample with an exact evaluation every 64 samples (≲ 64 roundings of 1e-16, ≈ 1e-14
///   of a line's amplitude per sample) and compares squared magnitudes for the peak. A bin
///   at a level L below the periodogram's peak then moves by ≲ 2·1e-14/√L relative:
///   asserted every bin within 1e-12 of the peak absolute, the bins above 1e-6 of the peak
///   and the lines' peak sensor accelerations within 1e-10 relative (2.3e-10 was seen on a
///   bin at 1e-12 of the peak);
/// * every band's mean squares and EDOF within 1e-10 relative: the exact band statistics
///   are the same sums reorganised (plain dot products with four partial sums, phases from a
///   mid-interval reference time, which cancels mathematically), so only the rounding
///   differs — ≲ 1e-13 for f64 sums of ≲ 10⁵ terms, the phases good to ≈ 1e-12 rad;
/// * the bounds E·q/ν with q the χ² quantile: statrs' quantile iteration stops once its step
///   is below 1e-9 (absolute; after a safeguarding bisection step the remaining error can be
///   a few such steps), so a ν different in the 13th digit can give a q different by a few
///   1e-9 (6.6e-9 relative seen on a 63 Hz lower bound, 2.6e-9 in q on a 4-car band);
///   asserted: the bounds' difference, expressed in q (|Δ|·ν/E), within 1e-8 beyond 1e-10
///   of the bound.
#[test]
fn fast_numerics_match_the_reference_forms() {
    let inputs = paper_inputs();
    let grid = FrequencyGrid {
        fmin_hz: 5.0,
        fmax_hz: 1000.0,
        // Log spacing ≤ half a 3.125 Hz bin up to ≈ 235 Hz, so at 160 km/h (Doppler spread
        // up to 12 bins there) at least 6 bands still take the exact statistics.
        points: 800,
        log: true,
    };
    let ps = PreparedSensor::new(
        &inputs.track,
        &sensor(0.5),
        &grid,
        &SensorSettings::default(),
    )
    .unwrap();
    let pt = PreparedTrack::new(&inputs, &grid).unwrap();
    let four = PreparedTrain::new(&inputs, &Consist::uniform(4, 19.0), &grid).unwrap();
    let set = WaysideSettings::new(12_800.0);
    let rel = |a: f64, b: f64| {
        if a == b {
            0.0
        } else {
            (a - b).abs() / a.abs().max(b.abs())
        }
    };
    for v in [80.0 / 3.6, 160.0 / 3.6] {
        let pairs = [
            (
                "1 car",
                wayside::predict(&pt, &ps, &inputs, v, &set).unwrap(),
                wayside::reference::predict(&pt, &ps, &inputs, v, &set).unwrap(),
            ),
            (
                "4 cars",
                wayside::predict_train(&four, &ps, &inputs, v, &set).unwrap(),
                wayside::reference::predict_train(&four, &ps, &inputs, v, &set).unwrap(),
            ),
        ];
        for (name, fast, slow) in &pairs {
            assert_eq!(bits(&fast.evolutionary.psd), bits(&slow.evolutionary.psd));
            assert_eq!(bits(&fast.grid_random_psd), bits(&slow.grid_random_psd));
            assert_eq!(bits(&fast.bins.random_psd), bits(&slow.bins.random_psd));
            assert_eq!(
                bits(&fast.quasi_static_accel_mps2),
                bits(&slow.quasi_static_accel_mps2)
            );
            assert_eq!(fast.warnings, slow.warnings);
            // Deterministic record: line phases by rotation between exact evaluations.
            let peak_det = slow
                .bins
                .deterministic_psd
                .iter()
                .cloned()
                .fold(0.0, f64::max);
            let mut worst_det = 0.0f64;
            for (x, y) in fast
                .bins
                .deterministic_psd
                .iter()
                .zip(&slow.bins.deterministic_psd)
            {
                assert!((x - y).abs() <= 1e-12 * peak_det, "{name}: {x:e} vs {y:e}");
                if *y > 1e-6 * peak_det {
                    worst_det = worst_det.max(rel(*x, *y));
                }
            }
            assert_eq!(fast.lines.len(), slow.lines.len());
            for (a, b) in fast.lines.iter().zip(&slow.lines) {
                assert_eq!(a.contact_force_n, b.contact_force_n);
                worst_det = worst_det.max(rel(a.sensor_peak_accel_mps2, b.sensor_peak_accel_mps2));
            }
            assert!(worst_det < 1e-10, "{name}: deterministic {worst_det:e}");
            // Bands that took the exact statistics: all but those the warning counts.
            let fallback: usize = fast
                .warnings
                .iter()
                .find(|w| w.contains("coarser than half a Welch bin"))
                .and_then(|w| w.split(' ').next()?.parse().ok())
                .unwrap_or(0);
            let exact = fast.bands.len() - fallback;
            assert!(
                exact >= 6,
                "{name}: only {exact} bands took the exact statistics"
            );
            let (mut worst, mut worst_q) = (0.0f64, 0.0f64);
            for (a, b) in fast.bands.iter().zip(&slow.bands) {
                for (x, y) in [
                    (a.random_mean_square, b.random_mean_square),
                    (a.mean_square, b.mean_square),
                    (a.edof, b.edof),
                ] {
                    worst = worst.max(rel(x, y));
                }
                // Bounds E·q/ν: q in units of its solver's stopping step.
                for (x, y) in [
                    (a.lower_mean_square, b.lower_mean_square),
                    (a.upper_mean_square, b.upper_mean_square),
                ] {
                    let q_err = (x - y).abs() * b.edof / b.mean_square.max(1e-300);
                    worst_q = worst_q.max((q_err - 1e-10 * y.abs()).max(0.0));
                }
            }
            eprintln!(
                "{name} at {:.0} km/h: band mean squares and EDOF within {worst:.1e} of the \
                 reference, χ² quantiles of the bounds within {worst_q:.1e}",
                v * 3.6
            );
            assert!(worst < 1e-10, "{name}: {worst:e}");
            assert!(worst_q < 1e-8, "{name}: quantiles {worst_q:e}");
        }
    }
}
