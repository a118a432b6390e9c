//! The run: build the rail, pads, train, contact and irregularity from the configuration,
//! start from static equilibrium and integrate.

use super::band::LocalVector;
use super::config::{TimeDomainConfig, default_zone_damping};
use super::contact::{ContactModel, ContactScratch};
use super::decimate::Decimator;
use super::error::{TimeDomainError, TimeDomainWarning};
use super::integrator::RailIntegrator;
use super::irregularity::IrregularityRealisation;
use super::output::{LossOfContact, RailSummary, SensorRecord, TimeDomainResult, WheelRecord};
use super::pad_fit::fit_pad;
use super::rail::{RailLayout, RailModel, dot_local};
use super::train::{CarIntegrator, Train};
use crate::model::pad::Pad;
use crate::model::track::Track;
use crate::model::vehicle::dof;
use std::f64::consts::PI;

/// Largest rail (DOFs), run (integration steps) and output (stored values) accepted.
pub const MAX_DOFS: usize = 4_000_000;
pub const MAX_STEPS: f64 = 1e9;
pub const MAX_OUTPUT_VALUES: f64 = 2.5e8;

/// Fitted pads deviating more than this (fraction, degrees) from the configured pad are
/// reported as a warning.
const PAD_WARN_MAGNITUDE: f64 = 0.05;
const PAD_WARN_PHASE_DEG: f64 = 5.0;

fn bad<T>(name: &'static str, value: f64, reason: &'static str) -> Result<T, TimeDomainError> {
    Err(TimeDomainError::InvalidParameter {
        name,
        value,
        reason,
    })
}

fn positive(name: &'static str, x: f64) -> Result<(), TimeDomainError> {
    if x > 0.0 && x.is_finite() {
        Ok(())
    } else {
        bad(name, x, "must be positive and finite")
    }
}

fn validate(track: &Track, c: &TimeDomainConfig) -> Result<(), TimeDomainError> {
    if !(c.speed_mps >= 0.0 && c.speed_mps.is_finite()) {
        return bad("speed_mps", c.speed_mps, "must be finite and non-negative");
    }
    if c.speed_mps > 150.0 {
        return bad(
            "speed_mps",
            c.speed_mps,
            "above 150 m/s (540 km/h) is outside this model",
        );
    }
    positive("duration_s", c.duration_s)?;
    positive("sample_rate_hz", c.sample_rate_hz)?;
    positive("max_freq_hz", c.max_freq_hz)?;
    if !c.lead_wheel_start_m.is_finite() {
        return bad("lead_wheel_start_m", c.lead_wheel_start_m, "must be finite");
    }
    if let Some(wf) = c.wheel_force {
        positive("wheel_force.freq_hz", wf.freq_hz)?;
        if !wf.amplitude_n.is_finite() {
            return bad("wheel_force.amplitude_n", wf.amplitude_n, "must be finite");
        }
    }
    if c.substeps == Some(0) {
        return bad("substeps", 0.0, "must be at least 1");
    }
    if c.max_freq_hz * c.dt_s() > 0.5 {
        return bad(
            "max_freq_hz",
            c.max_freq_hz,
            "lies above the Nyquist frequency of the integration step",
        );
    }
    if let Some(f) = c.irregularity_max_freq_hz {
        positive("irregularity_max_freq_hz", f)?;
    }
    positive("rail.margin_m", c.rail.margin_m.max(1e-300))?;
    if !(c.rail.damping_zone_m >= 0.0 && c.rail.damping_zone_m.is_finite()) {
        return bad(
            "rail.damping_zone_m",
            c.rail.damping_zone_m,
            "must be non-negative",
        );
    }
    if let Some(z) = c.rail.zone_damping_n_s_per_m2
        && !(z >= 0.0 && z.is_finite())
    {
        return bad("rail.zone_damping_n_s_per_m2", z, "must be non-negative");
    }
    positive("rail.rail_loss_reference_hz", c.rail.rail_loss_reference_hz)?;
    for s in &c.sensors {
        if !s.position_m.is_finite() {
            return bad("sensor position_m", s.position_m, "must be finite");
        }
    }
    positive("hertz coefficient", c.hertz.coefficient())?;
    let r = &track.rail;
    positive("rail youngs_modulus_pa", r.youngs_modulus_pa)?;
    positive("rail second_moment_m4", r.second_moment_m4)?;
    positive("rail mass_per_length_kg_per_m", r.mass_per_length_kg_per_m)?;
    positive("support spacing_m", track.spacing_m)?;
    if !(r.loss_factor >= 0.0 && r.loss_factor.is_finite()) {
        return bad("rail loss_factor", r.loss_factor, "must be non-negative");
    }
    if let Some(s) = &track.sleeper {
        positive("sleeper mass_kg", s.mass_kg)?;
        positive(
            "sleeper foundation_stiffness_n_per_m",
            s.foundation_stiffness_n_per_m,
        )?;
        if !(s.foundation_damping_n_s_per_m >= 0.0 && s.foundation_damping_n_s_per_m.is_finite()) {
            return bad(
                "sleeper foundation_damping_n_s_per_m",
                s.foundation_damping_n_s_per_m,
                "must be non-negative",
            );
        }
    }
    Ok(())
}

/// Default elements per span: the smallest n ≥ 4 with ≥ 8 elements per bending wavelength
/// λ_b = 2π (EI/(ω²m))^{1/4} at `freq_hz`.
pub fn default_elements_per_span(track: &Track, freq_hz: f64) -> usize {
    let omega = 2.0 * PI * freq_hz;
    let lambda = 2.0
        * PI
        * (track.bending_stiffness() / (omega * omega * track.mass_per_length())).powf(0.25);
    ((8.0 * track.spacing_m / lambda).ceil() as usize).clamp(4, 64)
}

/// Runs the time-domain simulation of `train` on `track` (its pad replaced by a fitted
/// generalised Maxwell series unless it already is one).
pub fn simulate(
    track: &Track,
    train: &Train,
    config: &TimeDomainConfig,
) -> Result<TimeDomainResult, TimeDomainError> {
    validate(track, config)?;
    train.validate()?;
    if let Some(wf) = config.wheel_force
        && wf.wheel >= train.wheel_count()
    {
        return bad(
            "wheel_force.wheel",
            wf.wheel as f64,
            "must be a wheel of the train",
        );
    }
    let mut warnings = Vec::new();
    let fit = fit_pad(&track.pad, &config.pad_fit)?;
    if fit.series.static_stiffness_n_per_m() <= 0.0 {
        return bad(
            "pad",
            fit.series.static_stiffness_n_per_m(),
            "the fitted pad has no static stiffness; widen the fit band downwards",
        );
    }
    if fit.max_magnitude_error() > PAD_WARN_MAGNITUDE
        || fit.max_phase_error_deg() > PAD_WARN_PHASE_DEG
    {
        warnings.push(TimeDomainWarning::PadFitError {
            max_magnitude_error: fit.max_magnitude_error(),
            max_phase_error_deg: fit.max_phase_error_deg(),
        });
    }
    let mut sim_track = track.clone();
    sim_track.pad = Pad::from_maxwell(fit.series);

    let substeps = config.substeps();
    let dt = config.dt_s();
    let fs = config.sample_rate_hz;
    let v = config.speed_mps;
    let n_out = (config.duration_s * fs + 1e-9).floor() as usize + 1;
    let n_steps = (n_out - 1) * substeps;
    if n_steps as f64 > MAX_STEPS {
        return Err(TimeDomainError::TooLarge {
            what: "integration steps",
            value: n_steps as f64,
            limit: MAX_STEPS,
        });
    }
    let lags = train.wheel_lags_m();
    let n_w = lags.len();
    let x0: Vec<f64> = lags.iter().map(|d| config.lead_wheel_start_m - d).collect();
    let travel = v * (n_steps as f64 * dt);
    let wheel_lo = x0.iter().copied().fold(f64::INFINITY, f64::min);
    let wheel_hi = config.lead_wheel_start_m + travel;
    let (mut lo, mut hi) = (wheel_lo, wheel_hi);
    for s in &config.sensors {
        lo = lo.min(s.position_m);
        hi = hi.max(s.position_m);
    }
    let l = track.spacing_m;
    let pad_out = config.rail.margin_m + config.rail.damping_zone_m;
    let first = ((lo - pad_out) / l).floor();
    let last = ((hi + pad_out) / l).ceil();
    let eps = config
        .rail
        .elements_per_span
        .unwrap_or_else(|| default_elements_per_span(track, config.max_freq_hz));
    let est_dofs = (last - first) * (2 * eps + 1) as f64;
    if est_dofs > MAX_DOFS as f64 {
        return Err(TimeDomainError::TooLarge {
            what: "rail degrees of freedom",
            value: est_dofs,
            limit: MAX_DOFS as f64,
        });
    }
    let channels = 2 * config.sensors.len() + 4 * n_w;
    let values = (n_out as f64) * (channels + n_w) as f64;
    if values > MAX_OUTPUT_VALUES {
        return Err(TimeDomainError::TooLarge {
            what: "stored output values",
            value: values,
            limit: MAX_OUTPUT_VALUES,
        });
    }
    let layout = RailLayout {
        first_support: first as i64,
        last_support: last as i64,
        elements_per_span: eps,
        damping_zone_m: config.rail.damping_zone_m,
        zone_damping_n_s_per_m2: config
            .rail
            .zone_damping_n_s_per_m2
            .unwrap_or_else(|| default_zone_damping(track.mass_per_length())),
        extra_nodes_m: config.sensors.iter().map(|s| s.position_m).collect(),
    };
    let eta = track.rail.loss_factor;
    let beta = if eta > 0.0 {
        let f = config.rail.rail_loss_reference_hz;
        warnings.push(TimeDomainWarning::RailLossAsStiffnessDamping {
            loss_factor: eta,
            reference_hz: f,
        });
        eta / (2.0 * PI * f)
    } else {
        0.0
    };
    let model = RailModel::new(&sim_track, &fit.series, &layout, beta)?;
    let rail_summary = RailSummary {
        range_m: model.range_m(),
        undamped_range_m: model.undamped_range_m(),
        elements_per_span: eps,
        dofs: model.dof_count(),
    };
    let (ulo, uhi) = model.undamped_range_m();
    let mut sensor_dofs = Vec::with_capacity(config.sensors.len());
    for s in &config.sensors {
        match model.node_z_dof(s.position_m) {
            Some(d) if s.position_m >= ulo && s.position_m <= uhi => sensor_dofs.push(d),
            _ => {
                return Err(TimeDomainError::SensorOutsideRail {
                    id: s.id.clone(),
                    position_m: s.position_m,
                    lo_m: ulo,
                    hi_m: uhi,
                });
            }
        }
    }
    let mut rail = RailIntegrator::new(model, dt)?;

    let irregularity = match &config.irregularity {
        Some(irr) => {
            let f_irr = config
                .irregularity_max_freq_hz
                .unwrap_or(config.max_freq_hz);
            // At v = 0 the wheels stay put: any wavelength resolves, use 1 cm.
            let lambda_min = if v > 0.0 { v / f_irr } else { 0.01 };
            Some(IrregularityRealisation::synthesise(
                irr,
                wheel_lo - 1.0,
                wheel_hi + 1.0,
                lambda_min,
                config.seed,
            )?)
        }
        None => None,
    };
    let r_at = |x: f64| irregularity.as_ref().map_or(0.0, |r| r.at(x));
    let r_slope = |x: f64| irregularity.as_ref().map_or(0.0, |r| r.slope(x));

    let mut cars = train
        .cars
        .iter()
        .enumerate()
        .map(|(i, c)| CarIntegrator::new(c, i, dt))
        .collect::<Result<Vec<_>, _>>()?;
    let static_loads: Vec<f64> = cars.iter().flat_map(|c| c.static_loads_n).collect();
    let c_h = config.hertz.coefficient();
    let contact = ContactModel::new(config.contact_law, c_h, &static_loads);

    // Static equilibrium at t = 0 (arms relaxed), with the quasi-static velocity of the
    // moving deflection basin so the start adds no transient of its own.
    let outside = |x: f64| TimeDomainError::InvalidParameter {
        name: "wheel position",
        value: x,
        reason: "lies outside the rail (internal layout error)",
    };
    let load_at = |rail: &RailIntegrator, x: f64, d: bool| {
        rail.model().load_vector(x, d).ok_or_else(|| outside(x))
    };
    let local_at =
        |rail: &RailIntegrator, x: f64| rail.model().local_flexibility(x).ok_or_else(|| outside(x));
    let mut loads0 = Vec::with_capacity(n_w);
    let mut slopes0 = Vec::with_capacity(n_w);
    let mut local0 = Vec::with_capacity(n_w);
    for (j, &x) in x0.iter().enumerate() {
        loads0.push((load_at(&rail, x, false)?, static_loads[j]));
        slopes0.push((load_at(&rail, x, true)?, static_loads[j] * v));
        local0.push(local_at(&rail, x)?);
    }
    let u0 = rail.static_response(&loads0)?;
    let v0 = rail.static_response(&slopes0)?;
    let mut p = static_loads.clone();
    for (c, car) in cars.iter_mut().enumerate() {
        let mut zw = [0.0; 4];
        let mut vw = [0.0; 4];
        for k in 0..4 {
            let j = 4 * c + k;
            let (n, _) = &loads0[j];
            let (dn, _) = &slopes0[j];
            let (c_loc, dc_loc) = local0[j];
            let q = static_loads[j];
            let zr = dot_local(n, &u0) + c_loc * q;
            let vr = dot_local(n, &v0) + v * dot_local(dn, &u0) + v * dc_loc * q;
            zw[k] = zr + r_at(x0[j]) + contact.static_compression_m(j);
            vw[k] = vr + v * r_slope(x0[j]);
        }
        car.set_static(zw, vw, c)?;
    }
    rail.set_state(0.0, u0, v0, &loads0)?;

    // Recording.
    let mut dec = Decimator::new(channels, substeps);
    let mut frame = vec![0.0; channels];
    let mut irr_out: Vec<Vec<f64>> = vec![Vec::with_capacity(n_out); n_w];
    let mut in_contact = vec![true; n_w];
    let mut extremes: Vec<(f64, f64)> = static_loads.iter().map(|q| (*q, *q)).collect();
    let mut loss = LossOfContact::default();
    let record = |rail: &RailIntegrator,
                  cars: &[CarIntegrator],
                  p: &[f64],
                  loads: &[LocalVector],
                  local: &[f64],
                  frame: &mut [f64]| {
        let (u, a) = (rail.displacement(), rail.acceleration());
        let ns = sensor_dofs.len();
        for (i, &d) in sensor_dofs.iter().enumerate() {
            frame[i] = a[d];
            frame[ns + i] = u[d];
        }
        let base = 2 * ns;
        for j in 0..n_w {
            let car = &cars[j / 4];
            let k = j % 4;
            frame[base + 4 * j] = p[j];
            frame[base + 4 * j + 1] = dot_local(&loads[j], u) + local[j] * p[j];
            frame[base + 4 * j + 2] = car.displacement()[dof::WHEEL1 + k];
            frame[base + 4 * j + 3] = car.acceleration()[dof::WHEEL1 + k];
        }
    };
    let mut loads: Vec<LocalVector> = loads0.iter().map(|(n, _)| n.clone()).collect();
    let mut local: Vec<f64> = local0.iter().map(|(c, _)| *c).collect();
    record(&rail, &cars, &p, &loads, &local, &mut frame);
    dec.push(&frame);
    for (j, &x) in x0.iter().enumerate() {
        irr_out[j].push(r_at(x));
    }

    let mut a = vec![0.0; n_w * n_w];
    let mut delta_star = vec![0.0; n_w];
    let mut responses: Vec<LocalVector> = Vec::with_capacity(n_w);
    let mut scratch = ContactScratch::default();
    for step in 1..=n_steps {
        let t = step as f64 * dt;
        rail.begin_step(&[]);
        responses.clear();
        for j in 0..n_w {
            let x = x0[j] + v * t;
            loads[j] = load_at(&rail, x, false)?;
            local[j] = local_at(&rail, x)?.0;
            responses.push(rail.unit_response(&loads[j]));
        }
        a.iter_mut().for_each(|x| *x = 0.0);
        for j in 0..n_w {
            let nj = &loads[j];
            for k in 0..n_w {
                let g = &responses[k];
                let mut s = 0.0;
                for (i, w) in nj.values.iter().enumerate() {
                    s += w * g.get(nj.start + i);
                }
                a[j * n_w + k] = s;
            }
            a[j * n_w + j] += local[j];
            delta_star[j] = -rail.predicted(nj) - r_at(x0[j] + v * t);
        }
        if let Some(wf) = config.wheel_force {
            let f = wf.amplitude_n * (2.0 * PI * wf.freq_hz * t).sin();
            cars[wf.wheel / 4].set_wheel_force(wf.wheel % 4, f);
        }
        for (c, car) in cars.iter_mut().enumerate() {
            let zw = car.begin_step();
            let g = car.wheel_flexibility();
            for r in 0..4 {
                delta_star[4 * c + r] += zw[r];
                for s in 0..4 {
                    a[(4 * c + r) * n_w + 4 * c + s] += g[(r, s)];
                }
            }
        }
        contact
            .solve(&delta_star, &a, &mut p, &mut scratch)
            .map_err(|wheel| TimeDomainError::ContactNotConverged { time_s: t, wheel })?;
        let triples: Vec<(&LocalVector, &LocalVector, f64)> = loads
            .iter()
            .zip(&responses)
            .zip(p.iter().copied())
            .map(|((n, g), pj)| (n, g, pj))
            .collect();
        rail.finish_step(&triples)?;
        for (c, car) in cars.iter_mut().enumerate() {
            car.finish_step(&p[4 * c..4 * c + 4]);
        }
        for j in 0..n_w {
            extremes[j] = (extremes[j].0.min(p[j]), extremes[j].1.max(p[j]));
            let lifted = p[j] <= 0.0;
            if lifted {
                loss.wheel_steps += 1;
                if in_contact[j] {
                    loss.events += 1;
                }
            }
            in_contact[j] = !lifted;
        }
        record(&rail, &cars, &p, &loads, &local, &mut frame);
        if !frame.iter().all(|x| x.is_finite()) {
            return Err(TimeDomainError::NonFinite { time_s: t });
        }
        dec.push(&frame);
        if step % substeps == 0 {
            for j in 0..n_w {
                irr_out[j].push(r_at(x0[j] + v * t));
            }
        }
    }
    if loss.wheel_steps > 0 {
        warnings.push(TimeDomainWarning::LossOfContact {
            wheel_steps: loss.wheel_steps,
            events: loss.events,
        });
    }
    let mut series = dec.finish(n_out).into_iter();
    let ns = config.sensors.len();
    let acc: Vec<Vec<f64>> = series.by_ref().take(ns).collect();
    let disp: Vec<Vec<f64>> = series.by_ref().take(ns).collect();
    let sensors = config
        .sensors
        .iter()
        .zip(acc.into_iter().zip(disp))
        .map(|(s, (a, d))| SensorRecord {
            id: s.id.clone(),
            position_m: s.position_m,
            acceleration_m_s2: a,
            displacement_m: d,
        })
        .collect();
    let mut wheels = Vec::with_capacity(n_w);
    for (j, irr) in irr_out.into_iter().enumerate() {
        let mut take = || series.next().unwrap_or_default();
        wheels.push(WheelRecord {
            car: j / 4,
            wheel: j % 4,
            start_position_m: x0[j],
            static_load_n: static_loads[j],
            min_contact_force_n: extremes[j].0,
            max_contact_force_n: extremes[j].1,
            contact_force_n: take(),
            rail_displacement_m: take(),
            wheel_displacement_m: take(),
            wheel_acceleration_m_s2: take(),
            irregularity_m: irr,
        });
    }
    Ok(TimeDomainResult {
        sample_rate_hz: fs,
        dt_s: dt,
        substeps,
        speed_mps: v,
        sensors,
        wheels,
        pad_fit: fit,
        track: sim_track,
        hertz_coefficient: c_h,
        irregularity,
        loss_of_contact: loss,
        rail: rail_summary,
        warnings,
    })
}
