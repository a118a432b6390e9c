//! Time-domain simulator speed (figures in BENCHMARKS.md, "Time-domain simulator"):
//! a standard passage — the train at 80 km/h over AAR 5 (extrapolated to 1 kHz) past a
//! mid-span rail sensor, from the leading wheel 8 m before the sensor until the last wheel
//! is 8 m past it — at 5120 Hz output and 1 kHz of interest (Δt = 48.8 µs), for one car
//! and for four cars. Real-time factor = simulated duration / median wall time
//! (target ≥ 1 for one car on one core). On a shared machine the wall time includes
//! waiting for a core; the bench therefore also prints the on-CPU time of a few runs
//! (Linux `/proc/thread-self/schedstat`), the single-core cost.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use symtrack::model::irregularity::{Extrapolate, Irregularity, Spectrum};
use symtrack::model::pad::{Pad, PadDamping};
use symtrack::model::track::{Rail, Track};
use symtrack::model::vehicle::Vehicle;
use symtrack::simulation::time_domain::{
    HertzSpec, SensorPoint, TimeDomainConfig, Train, simulate,
};

const SPACING_M: f64 = 0.4284;

fn track() -> Track {
    Track {
        rail: Rail {
            youngs_modulus_pa: 2.059e11,
            second_moment_m4: 3.217e-5,
            mass_per_length_kg_per_m: 60.64,
            loss_factor: 0.0,
        },
        generator: None,
        spacing_m: SPACING_M,
        elements_per_span: 7,
        span_model: symtrack::model::track::SpanModel::Elements,
        pad: Pad {
            k0_n_per_m: 1.6e7,
            f0_hz: 4.0,
            exponent: 0.131,
            damping: PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: 5e4,
                loss_factor: 0.0,
            },
            temperature: None,
        },
        sleeper: None,
    }
}

fn train(cars: usize) -> Train {
    let v = Vehicle::from_full(&Vehicle {
        car_body_mass_kg: 38000.0,
        car_body_pitch_inertia_kg_m2: 1.4e6,
        bogie_mass_kg: 3000.0,
        bogie_pitch_inertia_kg_m2: 2.0e3,
        wheel_mass_kg: 1500.0,
        primary_stiffness_n_per_m: 1.5e6,
        primary_damping_n_s_per_m: 1.5e4,
        secondary_stiffness_n_per_m: 0.35e6,
        secondary_damping_n_s_per_m: 3.0e4,
        half_bogie_distance_m: 6.3,
        half_wheelbase_m: 1.1,
    });
    Train::uniform(v, cars, 19.0, Some(70e3))
}

fn config(train: &Train) -> TimeDomainConfig {
    let mut c = TimeDomainConfig::new(
        80.0 / 3.6,
        HertzSpec::Linearised {
            stiffness_n_per_m: 1.189e9,
            at_load_n: 70e3,
        },
    );
    c.sensors = vec![SensorPoint {
        id: "rail_mid_span".into(),
        position_m: 0.5 * SPACING_M,
    }];
    c.irregularity = Some(Irregularity {
        spectrum: Spectrum::Aar { grade: 5 },
        extrapolate: Extrapolate::Formula,
        contact_filter: None,
    });
    c.passing(train, 8.0, 8.0)
}

/// Time this thread has spent on a CPU (s), if the kernel reports it.
fn on_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn bench_passage(c: &mut Criterion) {
    let t = track();
    let mut g = c.benchmark_group("time_domain");
    g.sample_size(10);
    for cars in [1usize, 4] {
        let tr = train(cars);
        let cfg = config(&tr);
        let probe = simulate(&t, &tr, &cfg).unwrap();
        eprintln!(
            "{cars} car(s): {:.3} s simulated, {} steps, rail {:.1} m ({} DOFs)",
            cfg.duration_s,
            (cfg.duration_s / probe.dt_s).round(),
            probe.rail.range_m.1 - probe.rail.range_m.0,
            probe.rail.dofs
        );
        if let Some(t0) = on_cpu_s() {
            let runs = 3;
            let w0 = std::time::Instant::now();
            for _ in 0..runs {
                black_box(simulate(&t, &tr, &cfg).unwrap());
            }
            let wall = w0.elapsed().as_secs_f64() / runs as f64;
            if let Some(t1) = on_cpu_s() {
                let cpu = (t1 - t0) / runs as f64;
                eprintln!(
                    "{cars} car(s): on-CPU {cpu:.3} s per run (real-time factor {:.2} on one core), wall {wall:.3} s",
                    cfg.duration_s / cpu
                );
            }
        }
        g.bench_function(format!("passage_{cars}car_5120Hz_fmax1000"), |b| {
            b.iter(|| black_box(simulate(&t, &tr, &cfg).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_passage);
criterion_main!(benches);
