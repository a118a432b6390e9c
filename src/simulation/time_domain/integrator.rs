//! Newmark average-acceleration integration of the finite rail (trapezoidal rule: no
//! numerical damping, second order, unconditionally stable), with the pads' Maxwell arms
//! integrated by the same rule so that the discrete system is exactly the continuous one
//! evaluated at the warped frequency ω̃ = (2/Δt)·tan(ωΔt/2).
//!
//! Per step the constant matrix K̂ = K + (2/Δt)C + (4/Δt²)M + Σ_pads Σ_arms β_i k_i b bᵀ,
//! factorised once, gives the increment Δu = K̂⁻¹(R + Σ_j b_j P_j): the part from the
//! known right-hand side R ([`RailIntegrator::begin_step`]) plus, per moving point load
//! P_j with load vector b_j, its unit response g_j = K̂⁻¹ b_j
//! ([`RailIntegrator::unit_response`], a local solve) — so the contact forces can be found
//! from a small system before the step is committed ([`RailIntegrator::finish_step`]).
//!
//! Maxwell arm i of a pad with deflection d (rail z minus sleeper z) obeys
//! ḟ + f/τ_i = k_i ḋ; the trapezoidal rule gives f⁺ = α_i f + β_i k_i Δd with
//! h = Δt/(2τ_i), α_i = (1 − h)/(1 + h), β_i = 1/(1 + h).
//!
//! The step is taken in incremental form: subtracting the equations of motion at t and
//! t + Δt, K̂ Δu = F(t + Δt) − F(t) + M(4/Δt·v + 2a) + 2C v + Σ_pads b Σ_i (1 − α_i) f_i,
//! which needs one product with M (C is diagonal unless the rail itself is damped) instead
//! of products with K, M and C. It relies on the state satisfying the equations of motion,
//! which [`RailIntegrator::set_state`] establishes and every step preserves exactly.

use super::band::{BandCholesky, LocalVector};
use super::error::TimeDomainError;
use super::rail::{RailModel, pad_block};

/// Trapezoidal coefficients of one Maxwell arm at the step size.
#[derive(Clone, Copy, Debug)]
struct Arm {
    alpha: f64,
    beta_k: f64,
}

/// The rail's state and its step machinery.
#[derive(Clone, Debug)]
pub struct RailIntegrator {
    model: RailModel,
    dt: f64,
    khat: BandCholesky,
    arms: Vec<Arm>,
    /// Arm forces, pad-major (pad p, arm i at p·arms + i) (N).
    arm_force: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Δu* of the current step (known loads only).
    du: Vec<f64>,
    /// 2·diag(C) when C is diagonal (then products with C are elementwise), else zeros.
    c2_diag: Vec<f64>,
    c_is_diagonal: bool,
    /// 4/Δt·v + 2a, kept up to date by the step (the vector M multiplies).
    w: Vec<f64>,
    /// Loads applied at the current time (known and contact), and the known loads of the
    /// step in progress.
    applied: Vec<(LocalVector, f64)>,
    pending: Vec<(LocalVector, f64)>,
    work: Vec<f64>,
    time_s: f64,
}

/// Relative truncation of local unit responses: entries below this × the peak are zero.
pub const LOCAL_TOLERANCE: f64 = 1e-17;

impl RailIntegrator {
    /// Prepares the step of size `dt_s` for `model`, starting at rest (u = v = a = 0).
    pub fn new(model: RailModel, dt_s: f64) -> Result<Self, TimeDomainError> {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return Err(TimeDomainError::InvalidParameter {
                name: "time step",
                value: dt_s,
                reason: "must be positive",
            });
        }
        let arms: Vec<Arm> = model
            .pad()
            .arms()
            .iter()
            .map(|arm| {
                let h = dt_s / (2.0 * arm.relaxation_time_s);
                Arm {
                    alpha: (1.0 - h) / (1.0 + h),
                    beta_k: arm.stiffness_n_per_m / (1.0 + h),
                }
            })
            .collect();
        let arm_stiffness: f64 = arms.iter().map(|a| a.beta_k).sum();
        let mut khat = model
            .k
            .combine(1.0, &model.c, 2.0 / dt_s)
            .and_then(|s| s.combine(1.0, &model.m, 4.0 / (dt_s * dt_s)))
            .ok_or(TimeDomainError::Assembly { row: 0, col: 0 })?;
        for s in model.supports() {
            pad_block(&mut khat, s, arm_stiffness)?;
        }
        let khat = BandCholesky::new(&khat)?;
        let n = model.dof_count();
        let n_arm = arms.len() * model.supports().len();
        let c_is_diagonal = model.c.is_diagonal();
        let c2_diag = if c_is_diagonal {
            model.c.diagonal().iter().map(|c| 2.0 * c).collect()
        } else {
            vec![0.0; n]
        };
        Ok(RailIntegrator {
            model,
            dt: dt_s,
            khat,
            arms,
            arm_force: vec![0.0; n_arm],
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            du: vec![0.0; n],
            c2_diag,
            c_is_diagonal,
            w: vec![0.0; n],
            applied: Vec::new(),
            pending: Vec::new(),
            work: vec![0.0; n],
            time_s: 0.0,
        })
    }

    pub fn model(&self) -> &RailModel {
        &self.model
    }

    pub fn dt_s(&self) -> f64 {
        self.dt
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn displacement(&self) -> &[f64] {
        &self.u
    }

    pub fn velocity(&self) -> &[f64] {
        &self.v
    }

    pub fn acceleration(&self) -> &[f64] {
        &self.a
    }

    /// Static displacement under the loads (N) at the given load vectors, with the pads'
    /// arms relaxed (static pad stiffness k_∞).
    pub fn static_response(
        &self,
        loads: &[(LocalVector, f64)],
    ) -> Result<Vec<f64>, TimeDomainError> {
        let ks = BandCholesky::new(&self.model.k)?;
        let mut f = vec![0.0; self.model.dof_count()];
        for (b, p) in loads {
            b.add_to(*p, &mut f);
        }
        ks.solve_in_place(&mut f);
        Ok(f)
    }

    /// Sets the state at t = `time_s` to displacement `u`, velocity `v`, relaxed pad arms
    /// and the acceleration that satisfies the equations of motion under `loads`
    /// (M a = F − K u − C v): a consistent start, so the trapezoidal rule adds no spurious
    /// oscillation.
    pub fn set_state(
        &mut self,
        time_s: f64,
        u: Vec<f64>,
        v: Vec<f64>,
        loads: &[(LocalVector, f64)],
    ) -> Result<(), TimeDomainError> {
        let n = self.model.dof_count();
        if u.len() != n || v.len() != n {
            return Err(TimeDomainError::InvalidParameter {
                name: "initial state length",
                value: u.len() as f64,
                reason: "must equal the rail's DOF count",
            });
        }
        let mut f = vec![0.0; n];
        for (b, p) in loads {
            b.add_to(*p, &mut f);
        }
        self.model.k.mul_add(-1.0, &u, &mut f);
        self.model.c.mul_add(-1.0, &v, &mut f);
        let mass = BandCholesky::new(&self.model.m)?;
        mass.solve_in_place(&mut f);
        self.u = u;
        self.v = v;
        self.a = f;
        for i in 0..n {
            self.w[i] = 4.0 / self.dt * self.v[i] + 2.0 * self.a[i];
        }
        self.arm_force.iter_mut().for_each(|x| *x = 0.0);
        self.applied = loads.to_vec();
        self.time_s = time_s;
        Ok(())
    }

    /// First half of a step to t + Δt: Δu* = K̂⁻¹ R for the known loads at t + Δt
    /// (`loads`, e.g. a prescribed point force; the moving contact forces come in
    /// [`finish_step`](Self::finish_step)).
    pub fn begin_step(&mut self, loads: &[(LocalVector, f64)]) {
        // R = F⁺ − F + M(4/Δt v + 2a) + 2C v + Σ_p b_p Σ_i (1 − α_i) f_{p,i}, built in Δu.
        let r = &mut self.du;
        self.model
            .m
            .mul_plus_diagonal(&self.w, &self.c2_diag, &self.v, r);
        if !self.c_is_diagonal {
            self.model.c.mul_add(2.0, &self.v, r);
        }
        for (b, p) in loads {
            b.add_to(*p, r);
        }
        for (b, p) in &self.applied {
            b.add_to(-*p, r);
        }
        let na = self.arms.len();
        if na > 0 {
            for (p, s) in self.model.supports().iter().enumerate() {
                let f: f64 = self
                    .arms
                    .iter()
                    .zip(&self.arm_force[p * na..(p + 1) * na])
                    .map(|(arm, f)| (1.0 - arm.alpha) * f)
                    .sum();
                r[s.rail_dof] += f;
                if let Some(sd) = s.sleeper_dof {
                    r[sd] -= f;
                }
            }
        }
        self.pending.clear();
        self.pending.extend_from_slice(loads);
        self.khat.solve_in_place(&mut self.du);
    }

    /// g = K̂⁻¹ b for a point load vector b (local solve, truncated at
    /// [`LOCAL_TOLERANCE`] of its peak).
    pub fn unit_response(&mut self, b: &LocalVector) -> LocalVector {
        self.khat.solve_local(b, LOCAL_TOLERANCE, &mut self.work)
    }

    /// Displacement at t + Δt if the step were committed with no further loads:
    /// bᵀ(u + Δu*) for load vector b.
    pub fn predicted(&self, b: &LocalVector) -> f64 {
        b.values
            .iter()
            .enumerate()
            .map(|(k, w)| w * (self.u[b.start + k] + self.du[b.start + k]))
            .sum()
    }

    /// Completes the step with the point loads P_j (load vector b_j, unit response
    /// g_j = K̂⁻¹ b_j): Δu = Δu* + Σ P_j g_j; updates u, v, a and the arm forces.
    pub fn finish_step(
        &mut self,
        point_loads: &[(&LocalVector, &LocalVector, f64)],
    ) -> Result<(), TimeDomainError> {
        for (_, g, p) in point_loads {
            g.add_to(*p, &mut self.du);
        }
        std::mem::swap(&mut self.applied, &mut self.pending);
        for (b, _, p) in point_loads {
            self.applied.push(((*b).clone(), *p));
        }
        let dt = self.dt;
        let (c0, c1, c2) = (4.0 / (dt * dt), 4.0 / dt, 2.0 / dt);
        let mut finite = true;
        for i in 0..self.u.len() {
            let d = self.du[i];
            let v_old = self.v[i];
            let a_new = c0 * d - c1 * v_old - self.a[i];
            let v_new = c2 * d - v_old;
            self.v[i] = v_new;
            self.a[i] = a_new;
            self.u[i] += d;
            self.w[i] = c1 * v_new + 2.0 * a_new;
            finite &= a_new.is_finite();
        }
        let na = self.arms.len();
        if na > 0 {
            for (p, s) in self.model.supports().iter().enumerate() {
                let dd = self.du[s.rail_dof] - s.sleeper_dof.map_or(0.0, |sd| self.du[sd]);
                for (arm, f) in self
                    .arms
                    .iter()
                    .zip(&mut self.arm_force[p * na..(p + 1) * na])
                {
                    *f = arm.alpha * *f + arm.beta_k * dd;
                }
            }
        }
        self.time_s += dt;
        if !finite {
            return Err(TimeDomainError::NonFinite {
                time_s: self.time_s,
            });
        }
        Ok(())
    }

    /// Total pad force at each support (k_∞ d + c_∞ ḋ + Σ arm forces) (N), positive in
    /// compression.
    pub fn pad_forces(&self) -> Vec<f64> {
        let pad = self.model.pad();
        let na = self.arms.len();
        self.model
            .supports()
            .iter()
            .enumerate()
            .map(|(p, s)| {
                let d = self.u[s.rail_dof] - s.sleeper_dof.map_or(0.0, |sd| self.u[sd]);
                let dv = self.v[s.rail_dof] - s.sleeper_dof.map_or(0.0, |sd| self.v[sd]);
                pad.static_stiffness_n_per_m() * d
                    + pad.viscous_n_s_per_m() * dv
                    + self.arm_force[p * na..(p + 1) * na].iter().sum::<f64>()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pad::{MaxwellSeries, Pad, PadDamping};
    use crate::model::track::{Rail, Track};
    use crate::simulation::time_domain::rail::RailLayout;

    /// The trapezoidal rule conserves the energy ½vᵀMv + ½uᵀKu of an undamped linear
    /// system exactly (up to round-off), whatever the step: an undamped rail on undamped
    /// pads, released from a static deflection, keeps its energy over 2000 steps.
    #[test]
    fn undamped_rail_conserves_energy() {
        let t = Track {
            rail: Rail {
                youngs_modulus_pa: 2.059e11,
                second_moment_m4: 3.217e-5,
                mass_per_length_kg_per_m: 60.64,
                loss_factor: 0.0,
            },
            generator: None,
            spacing_m: 0.6,
            elements_per_span: 4,
            span_model: crate::model::track::SpanModel::Elements,
            pad: Pad::constant(
                2e7,
                PadDamping::ViscousHysteretic {
                    viscous_n_s_per_m: 0.0,
                    loss_factor: 0.0,
                },
            ),
            sleeper: None,
        };
        let layout = RailLayout {
            first_support: -10,
            last_support: 10,
            elements_per_span: 4,
            damping_zone_m: 0.0,
            zone_damping_n_s_per_m2: 0.0,
            extra_nodes_m: vec![],
        };
        let series = MaxwellSeries::new(2e7, 0.0, &[]).unwrap();
        let model = RailModel::new(&t, &series, &layout, 0.0).unwrap();
        let mut integ = RailIntegrator::new(model, 1e-4).unwrap();
        let b = integ.model().load_vector(0.3, false).unwrap();
        let u0 = integ.static_response(&[(b, 1e4)]).unwrap();
        let n = u0.len();
        integ.set_state(0.0, u0, vec![0.0; n], &[]).unwrap();
        let energy = |i: &RailIntegrator| {
            let mut mv = vec![0.0; n];
            i.model().m.mul_add(1.0, i.velocity(), &mut mv);
            let mut ku = vec![0.0; n];
            i.model().k.mul_add(1.0, i.displacement(), &mut ku);
            0.5 * (0..n)
                .map(|k| i.velocity()[k] * mv[k] + i.displacement()[k] * ku[k])
                .sum::<f64>()
        };
        let e0 = energy(&integ);
        for _ in 0..2000 {
            integ.begin_step(&[]);
            integ.finish_step(&[]).unwrap();
        }
        let e1 = energy(&integ);
        assert!((e1 / e0 - 1.0).abs() < 1e-9, "{e0} → {e1}");
        // The state did move (kinetic energy is a good part of the total).
        let mut mv = vec![0.0; n];
        integ.model().m.mul_add(1.0, integ.velocity(), &mut mv);
        let kinetic = 0.5 * (0..n).map(|k| integ.velocity()[k] * mv[k]).sum::<f64>();
        assert!(kinetic > 1e-3 * e0);
    }
}
