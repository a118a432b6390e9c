//! Linearised Hertz wheel–rail contact (docs/model.md, "Wheel-rail contact"): P = (δ/G)^{3/2} linearised about
//! the static wheel load P0 gives k_h = (3/2) P0^{1/3} / G.

/// Wheel tread profile, which sets Zhai's contact constant G(R).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tread {
    /// New conical tread: G = 4.57e-8 R^{−0.149} m/N^{2/3}.
    Conical,
    /// Worn (LM-type) tread: G = 3.86e-8 R^{−0.115} m/N^{2/3}.
    Worn,
}

/// Contact constant G (m/N^{2/3}) for wheel rolling radius `radius_m`.
pub fn hertz_constant(tread: Tread, radius_m: f64) -> f64 {
    match tread {
        Tread::Conical => 4.57e-8 * radius_m.powf(-0.149),
        Tread::Worn => 3.86e-8 * radius_m.powf(-0.115),
    }
}

/// Linearised contact stiffness k_h (N/m) at static wheel load `static_load_n` (N).
pub fn hertz_stiffness(tread: Tread, radius_m: f64, static_load_n: f64) -> f64 {
    1.5 * static_load_n.cbrt() / hertz_constant(tread, radius_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worked_values() {
        // k_h = 1.189e9 (conical) and 1.449e9 N/m (worn) at R = 0.42 m, P0 = 70 kN; given
        // to 4 significant figures, so ±0.05 %.
        let kc = hertz_stiffness(Tread::Conical, 0.42, 70e3);
        let kw = hertz_stiffness(Tread::Worn, 0.42, 70e3);
        assert!((kc / 1.189e9 - 1.0).abs() < 5e-4, "{kc}");
        assert!((kw / 1.449e9 - 1.0).abs() < 5e-4, "{kw}");
        assert!((hertz_stiffness(Tread::Conical, 0.42, 61.3e3) / 1.137e9 - 1.0).abs() < 5e-4);
        // Static compression δ0 = G P0^{2/3} = 8.8e-5 m.
        let d0 = hertz_constant(Tread::Conical, 0.42) * 70e3_f64.powf(2.0 / 3.0);
        assert!((d0 - 8.8e-5).abs() < 1e-6);
    }
}
