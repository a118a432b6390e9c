//! The train: cars of the per-rail 10-DOF vehicle (`model::vehicle::Vehicle`) one behind
//! the other, each with its static wheel loads, and the Newmark integration of each car.
//!
//! Cars are not coupled dynamically (no coupler stiffness): the spacing only sets where
//! their wheels run. Every car carries its own weight (per-rail masses × g on the
//! translational DOFs); a static wheel load different from the weight is applied as a
//! constant force on that wheel (a preload), so it sets the contact's operating point — as
//! the configured static load sets k_h in the frequency-domain engine — without changing
//! the vehicle's dynamics.

use super::error::TimeDomainError;
use crate::model::vehicle::{Mat10, STANDARD_GRAVITY, Vehicle, dof};
use nalgebra::{SMatrix, SVector};

/// One car.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Car {
    /// Per-rail vehicle (half of a symmetric car, see `Vehicle::from_full`).
    pub vehicle: Vehicle,
    /// Static load of each wheel, front first (N); `None`: the car's weight.
    pub static_wheel_loads_n: Option<[f64; 4]>,
}

/// Cars in running order (car 0 leads).
#[derive(Clone, Debug, PartialEq)]
pub struct Train {
    pub cars: Vec<Car>,
    /// Distance between the centres of consecutive cars (m).
    pub car_spacing_m: f64,
}

type Vec10 = SVector<f64, 10>;

impl Train {
    /// One car carrying its weight.
    pub fn single(vehicle: Vehicle) -> Train {
        Train::uniform(vehicle, 1, 0.0, None)
    }

    /// `cars` identical cars at centre spacing `car_spacing_m`, all with wheel loads
    /// `static_wheel_load_n` (or their weight).
    pub fn uniform(
        vehicle: Vehicle,
        cars: usize,
        car_spacing_m: f64,
        static_wheel_load_n: Option<f64>,
    ) -> Train {
        Train {
            cars: vec![
                Car {
                    vehicle,
                    static_wheel_loads_n: static_wheel_load_n.map(|q| [q; 4]),
                };
                cars
            ],
            car_spacing_m,
        }
    }

    pub fn wheel_count(&self) -> usize {
        4 * self.cars.len()
    }

    /// Distance of every wheel behind the leading wheel (m), car-major (car c, wheel j
    /// at 4c + j).
    pub fn wheel_lags_m(&self) -> Vec<f64> {
        let lead = self
            .cars
            .first()
            .map_or(0.0, |c| c.vehicle.wheel_offsets_m()[0]);
        let mut out = Vec::with_capacity(self.wheel_count());
        for (c, car) in self.cars.iter().enumerate() {
            let centre = -(c as f64) * self.car_spacing_m;
            for x in car.vehicle.wheel_offsets_m() {
                out.push(lead - (centre + x));
            }
        }
        out
    }

    pub(crate) fn validate(&self) -> Result<(), TimeDomainError> {
        if self.cars.is_empty() {
            return Err(TimeDomainError::NoCars);
        }
        let bad = |name, value: f64, reason| {
            Err(TimeDomainError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        for car in &self.cars {
            let v = &car.vehicle;
            for (name, x) in [
                ("car_body_mass_kg", v.car_body_mass_kg),
                (
                    "car_body_pitch_inertia_kg_m2",
                    v.car_body_pitch_inertia_kg_m2,
                ),
                ("bogie_mass_kg", v.bogie_mass_kg),
                ("bogie_pitch_inertia_kg_m2", v.bogie_pitch_inertia_kg_m2),
                ("wheel_mass_kg", v.wheel_mass_kg),
                ("primary_stiffness_n_per_m", v.primary_stiffness_n_per_m),
                ("secondary_stiffness_n_per_m", v.secondary_stiffness_n_per_m),
                ("half_bogie_distance_m", v.half_bogie_distance_m),
                ("half_wheelbase_m", v.half_wheelbase_m),
            ] {
                if !(x > 0.0 && x.is_finite()) {
                    return bad(name, x, "must be positive");
                }
            }
            for (name, x) in [
                ("primary_damping_n_s_per_m", v.primary_damping_n_s_per_m),
                ("secondary_damping_n_s_per_m", v.secondary_damping_n_s_per_m),
            ] {
                if !(x >= 0.0 && x.is_finite()) {
                    return bad(name, x, "must be non-negative");
                }
            }
            if v.half_wheelbase_m >= v.half_bogie_distance_m {
                return bad(
                    "half_wheelbase_m",
                    v.half_wheelbase_m,
                    "must be shorter than half the bogie distance",
                );
            }
            if let Some(q) = car.static_wheel_loads_n
                && let Some(bad_q) = q.iter().find(|x| !(**x > 0.0 && x.is_finite()))
            {
                return bad("static_wheel_load_n", *bad_q, "must be positive");
            }
        }
        if self.cars.len() > 1 {
            let extent = self
                .cars
                .iter()
                .map(|c| c.vehicle.half_bogie_distance_m + c.vehicle.half_wheelbase_m)
                .fold(0.0, f64::max);
            if !(self.car_spacing_m > 2.0 * extent && self.car_spacing_m.is_finite()) {
                return bad(
                    "car_spacing_m",
                    self.car_spacing_m,
                    "must exceed the wheel extent of a car",
                );
            }
        }
        Ok(())
    }
}

/// Gravity forces on the per-rail masses (N), translational DOFs only.
fn gravity(v: &Vehicle) -> Vec10 {
    let mut f = Vec10::zeros();
    f[dof::CAR_BOUNCE] = v.car_body_mass_kg * STANDARD_GRAVITY;
    f[dof::BOGIE1_BOUNCE] = v.bogie_mass_kg * STANDARD_GRAVITY;
    f[dof::BOGIE2_BOUNCE] = v.bogie_mass_kg * STANDARD_GRAVITY;
    for j in 0..4 {
        f[dof::WHEEL1 + j] = v.wheel_mass_kg * STANDARD_GRAVITY;
    }
    f
}

/// Static wheel loads of a car carrying its own weight (N): wheel reactions of the
/// vehicle on immovable wheels.
pub fn weight_wheel_loads(v: &Vehicle) -> Result<[f64; 4], TimeDomainError> {
    let (k, _, _) = v.matrices();
    let g = gravity(v);
    let kss = k.fixed_view::<6, 6>(0, 0).into_owned();
    let zs = kss
        .lu()
        .solve(&g.fixed_rows::<6>(0).into_owned())
        .ok_or(TimeDomainError::SingularVehicle { car: 0 })?;
    let kws = k.fixed_view::<4, 6>(6, 0).into_owned();
    let q = g.fixed_rows::<4>(6).into_owned() - kws * zs;
    Ok([q[0], q[1], q[2], q[3]])
}

/// Newmark state of one car.
#[derive(Clone, Debug)]
pub struct CarIntegrator {
    k: Mat10,
    c: Mat10,
    m: Mat10,
    khat_inv: Mat10,
    /// Gravity + preload (N).
    load: Vec10,
    /// Gravity + preload without any external wheel force (N).
    base_load: Vec10,
    dt: f64,
    pub(crate) w: Vec10,
    pub(crate) wv: Vec10,
    pub(crate) wa: Vec10,
    dw: Vec10,
    /// Static wheel loads (N).
    pub static_loads_n: [f64; 4],
}

impl CarIntegrator {
    pub fn new(car: &Car, index: usize, dt_s: f64) -> Result<Self, TimeDomainError> {
        let v = &car.vehicle;
        let (k, c, m) = v.matrices();
        let weight =
            weight_wheel_loads(v).map_err(|_| TimeDomainError::SingularVehicle { car: index })?;
        let target = car.static_wheel_loads_n.unwrap_or(weight);
        let mut load = gravity(v);
        for j in 0..4 {
            load[dof::WHEEL1 + j] += target[j] - weight[j];
        }
        let khat = k + c * (2.0 / dt_s) + m * (4.0 / (dt_s * dt_s));
        let khat_inv = khat
            .try_inverse()
            .ok_or(TimeDomainError::SingularVehicle { car: index })?;
        Ok(CarIntegrator {
            k,
            c,
            m,
            khat_inv,
            load,
            base_load: load,
            dt: dt_s,
            w: Vec10::zeros(),
            wv: Vec10::zeros(),
            wa: Vec10::zeros(),
            dw: Vec10::zeros(),
            static_loads_n: target,
        })
    }

    /// Static state with the wheels at `wheel_z_m` and the contact forces equal to the
    /// static loads: the sprung DOFs solve K_ss z_s = F_s − K_sw z_w. `wheel_v` are the
    /// wheel velocities (m/s) of the start; the sprung bodies start at rest. The
    /// acceleration follows from the equations of motion.
    pub fn set_static(
        &mut self,
        wheel_z_m: [f64; 4],
        wheel_v_mps: [f64; 4],
        index: usize,
    ) -> Result<(), TimeDomainError> {
        let kss = self.k.fixed_view::<6, 6>(0, 0).into_owned();
        let ksw = self.k.fixed_view::<6, 4>(0, 6).into_owned();
        let zw = SVector::<f64, 4>::from_column_slice(&wheel_z_m);
        let rhs = self.load.fixed_rows::<6>(0).into_owned() - ksw * zw;
        let zs = kss
            .lu()
            .solve(&rhs)
            .ok_or(TimeDomainError::SingularVehicle { car: index })?;
        self.w.fixed_rows_mut::<6>(0).copy_from(&zs);
        self.w.fixed_rows_mut::<4>(6).copy_from(&zw);
        self.wv = Vec10::zeros();
        self.wv
            .fixed_rows_mut::<4>(6)
            .copy_from(&SVector::<f64, 4>::from_column_slice(&wheel_v_mps));
        let p = SVector::<f64, 4>::from_column_slice(&self.static_loads_n);
        self.wa = self.acceleration_for(&p);
        Ok(())
    }

    fn acceleration_for(&self, p: &SVector<f64, 4>) -> Vec10 {
        let mut f = self.load - self.k * self.w - self.c * self.wv;
        for j in 0..4 {
            f[dof::WHEEL1 + j] -= p[j];
        }
        // M is diagonal.
        Vec10::from_fn(|i, _| f[i] / self.m[(i, i)])
    }

    /// External downward force `force_n` (N) on wheel `wheel` (0–3) from the next
    /// [`begin_step`](Self::begin_step) on (it is the load at the end of that step).
    pub fn set_wheel_force(&mut self, wheel: usize, force_n: f64) {
        self.load[dof::WHEEL1 + wheel] = self.base_load[dof::WHEEL1 + wheel] + force_n;
    }

    /// Wheel flexibility over one step, B K̂⁻¹ Bᵀ (m/N), row-major 4×4.
    pub fn wheel_flexibility(&self) -> SMatrix<f64, 4, 4> {
        self.khat_inv.fixed_view::<4, 4>(6, 6).into_owned()
    }

    /// First half of the step: Δw* without contact forces; returns the wheels' predicted
    /// displacements at t + Δt.
    pub fn begin_step(&mut self) -> [f64; 4] {
        let dt = self.dt;
        let rhs = self.load - self.k * self.w
            + self.m * (self.wv * (4.0 / dt) + self.wa)
            + self.c * self.wv;
        self.dw = self.khat_inv * rhs;
        std::array::from_fn(|j| self.w[dof::WHEEL1 + j] + self.dw[dof::WHEEL1 + j])
    }

    /// Completes the step with contact forces `p` (N, pushing the wheels up).
    pub fn finish_step(&mut self, p: &[f64]) {
        for j in 0..4 {
            self.dw -= self.khat_inv.column(dof::WHEEL1 + j) * p[j];
        }
        let dt = self.dt;
        let a_new = self.dw * (4.0 / (dt * dt)) - self.wv * (4.0 / dt) - self.wa;
        self.wv = self.dw * (2.0 / dt) - self.wv;
        self.wa = a_new;
        self.w += self.dw;
    }

    pub fn displacement(&self) -> &Vec10 {
        &self.w
    }

    pub fn acceleration(&self) -> &Vec10 {
        &self.wa
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metro() -> Vehicle {
        Vehicle::from_full(&Vehicle {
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
        })
    }

    #[test]
    fn weight_is_shared_equally_by_a_symmetric_car() {
        let v = metro();
        let q = weight_wheel_loads(&v).unwrap();
        for qj in q {
            assert!((qj / v.static_wheel_load_n() - 1.0).abs() < 1e-12, "{q:?}");
        }
    }

    #[test]
    fn wheel_lags_follow_the_car_geometry() {
        let t = Train::uniform(metro(), 2, 19.0, None);
        let d = t.wheel_lags_m();
        let expect = [0.0, 2.2, 12.6, 14.8, 19.0, 21.2, 31.6, 33.8];
        for (a, b) in d.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{d:?}");
        }
        assert!(t.validate().is_ok());
        assert!(Train::uniform(metro(), 2, 10.0, None).validate().is_err());
    }
}
