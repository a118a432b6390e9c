//! Arithmetic over a batch of frequencies ("lanes"), so the per-frequency kernels of the
//! exact-span track and the coupled solve are written once and run either for one
//! frequency (`f64`) or for [`WIDTH`] frequencies side by side ([`F4`], which the
//! compiler turns into SIMD instructions).
//!
//! Every lane of an `F4` operation is the same IEEE operation as the `f64` one — no fused
//! multiply–add, transcendental functions per lane through the same libm calls, branches
//! as per-lane selects — so a batch of frequencies gives bit for bit the results of the
//! frequencies one at a time. Kernels report per-lane failures as masks; a batch with a
//! failed lane is recomputed one frequency at a time, which gives the proper error.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// Frequencies per batch.
pub const WIDTH: usize = 4;

/// A real number per lane.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + std::fmt::Debug
{
    /// One boolean per lane.
    type Mask: Mask;
    /// Lanes.
    const LANES: usize;
    fn splat(x: f64) -> Self;
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    fn lane(self, i: usize) -> f64;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `f64::max` per lane.
    fn max(self, o: Self) -> Self;
    fn copysign(self, sign: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    /// `m ? a : b` per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// `f` applied per lane (libm functions).
    #[inline(always)]
    fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        Self::from_fn(|i| f(self.lane(i)))
    }
}

/// Per-lane booleans.
pub trait Mask: Copy + std::fmt::Debug {
    fn splat(b: bool) -> Self;
    fn lane(self, i: usize) -> bool;
    fn any(self) -> bool;
    fn all(self) -> bool;
    fn and(self, o: Self) -> Self;
    fn or(self, o: Self) -> Self;
    fn not(self) -> Self;
}

impl Mask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        self & o
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        self | o
    }
    #[inline(always)]
    fn not(self) -> Self {
        !self
    }
}

impl Real for f64 {
    type Mask = bool;
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}

/// [`WIDTH`] reals, one per frequency of a batch.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct F4(pub [f64; WIDTH]);

/// [`WIDTH`] booleans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct M4(pub [bool; WIDTH]);

impl Mask for M4 {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        M4([b; WIDTH])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i]
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0[0] | self.0[1] | self.0[2] | self.0[3]
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.0[0] & self.0[1] & self.0[2] & self.0[3]
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        M4(std::array::from_fn(|i| self.0[i] & o.0[i]))
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        M4(std::array::from_fn(|i| self.0[i] | o.0[i]))
    }
    #[inline(always)]
    fn not(self) -> Self {
        M4(self.0.map(|b| !b))
    }
}

macro_rules! f4_binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                let (a, b) = (self.0, o.0);
                F4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $tr<f64> for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: f64) -> F4 {
                let a = self.0;
                F4([a[0] $op o, a[1] $op o, a[2] $op o, a[3] $op o])
            }
        }
    };
}
f4_binop!(Add, add, +);
f4_binop!(Sub, sub, -);
f4_binop!(Mul, mul, *);
f4_binop!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(self.0.map(|x| -x))
    }
}

macro_rules! f4_cmp {
    ($f:ident, $op:tt) => {
        #[inline(always)]
        fn $f(self, o: Self) -> M4 {
            let (a, b) = (self.0, o.0);
            M4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
        }
    };
}

impl Real for F4 {
    type Mask = M4;
    const LANES: usize = WIDTH;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F4([x; WIDTH])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        F4(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F4(self.0.map(f64::abs))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F4(std::array::from_fn(|i| self.0[i].max(o.0[i])))
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        F4(std::array::from_fn(|i| self.0[i].copysign(sign.0[i])))
    }
    f4_cmp!(lt, <);
    f4_cmp!(le, <=);
    f4_cmp!(ge, >=);
    f4_cmp!(gt, >);
    f4_cmp!(eq, ==);
    #[inline(always)]
    fn is_finite(self) -> M4 {
        M4(self.0.map(f64::is_finite))
    }
    #[inline(always)]
    fn select(m: M4, a: Self, b: Self) -> Self {
        F4(std::array::from_fn(
            |i| if m.0[i] { a.0[i] } else { b.0[i] },
        ))
    }
}

/// A complex number per lane. The operations are spelled out here (the same formulas as
/// num-complex's) so that `Cx<f64>` and `Cx<F4>` round alike.
#[derive(Clone, Copy, Debug)]
pub struct Cx<R> {
    pub re: R,
    pub im: R,
}

impl<R: Real> Cx<R> {
    #[inline(always)]
    pub fn new(re: R, im: R) -> Self {
        Cx { re, im }
    }
    #[inline(always)]
    pub fn real(x: f64) -> Self {
        Cx::new(R::splat(x), R::splat(0.0))
    }
    #[inline(always)]
    pub fn zero() -> Self {
        Cx::real(0.0)
    }
    #[inline(always)]
    pub fn splat(z: num_complex::Complex64) -> Self {
        Cx::new(R::splat(z.re), R::splat(z.im))
    }
    /// Lane `i` as a num-complex value.
    #[inline(always)]
    pub fn lane(self, i: usize) -> num_complex::Complex64 {
        num_complex::Complex64::new(self.re.lane(i), self.im.lane(i))
    }
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> num_complex::Complex64) -> Self {
        let mut re = [0.0; WIDTH];
        let mut im = [0.0; WIDTH];
        for i in 0..R::LANES {
            let z = f(i);
            re[i] = z.re;
            im[i] = z.im;
        }
        Cx::new(R::from_fn(|i| re[i]), R::from_fn(|i| im[i]))
    }
    #[inline(always)]
    pub fn norm_sqr(self) -> R {
        self.re * self.re + self.im * self.im
    }
    /// |re| + |im|.
    #[inline(always)]
    pub fn l1_norm(self) -> R {
        self.re.abs() + self.im.abs()
    }
    #[inline(always)]
    pub fn conj(self) -> Self {
        Cx::new(self.re, -self.im)
    }
    /// 1/z as conj(z)/|z|².
    #[inline(always)]
    pub fn inv(self) -> Self {
        let n = self.norm_sqr();
        Cx::new(self.re / n, -self.im / n)
    }
    #[inline(always)]
    pub fn scale(self, s: R) -> Self {
        Cx::new(self.re * s, self.im * s)
    }
    #[inline(always)]
    pub fn is_finite(self) -> R::Mask {
        self.re.is_finite().and(self.im.is_finite())
    }
    #[inline(always)]
    pub fn select(m: R::Mask, a: Self, b: Self) -> Self {
        Cx::new(R::select(m, a.re, b.re), R::select(m, a.im, b.im))
    }
}

impl<R: Real> Add for Cx<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Cx::new(self.re + o.re, self.im + o.im)
    }
}
impl<R: Real> Sub for Cx<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Cx::new(self.re - o.re, self.im - o.im)
    }
}
impl<R: Real> Mul for Cx<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Cx::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}
impl<R: Real> Mul<f64> for Cx<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        Cx::new(self.re * o, self.im * o)
    }
}
impl<R: Real> Add<f64> for Cx<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: f64) -> Self {
        Cx::new(self.re + o, self.im)
    }
}
impl<R: Real> Sub<f64> for Cx<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: f64) -> Self {
        Cx::new(self.re - o, self.im)
    }
}
impl<R: Real> Div for Cx<R> {
    type Output = Self;
    /// (a conj b)/|b|², as num-complex.
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let n = o.norm_sqr();
        Cx::new(
            (self.re * o.re + self.im * o.im) / n,
            (self.im * o.re - self.re * o.im) / n,
        )
    }
}
impl<R: Real> Neg for Cx<R> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Cx::new(-self.re, -self.im)
    }
}
impl<R: Real> AddAssign for Cx<R> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<R: Real> SubAssign for Cx<R> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// Principal square root by the algebraic formula (no trigonometry), Re ≥ 0; accurate to
/// a few ulps for |z| < 1e150 (|z|² is formed directly).
#[inline(always)]
pub fn csqrt<R: Real>(z: Cx<R>) -> Cx<R> {
    let (a, b) = (z.re, z.im);
    let r = (a * a + b * b).sqrt();
    let pos = a.ge(R::splat(0.0));
    // Re z ≥ 0: t = √((r + a)/2), result (t, b/2t); else t = √((r − a)/2), (|b|/2t, ±t).
    let t = (R::select(pos, r + a, r - a) * 0.5).sqrt();
    let two_t = t * 2.0;
    let zero = r.eq(R::splat(0.0));
    let re = R::select(pos, t, b.abs() / two_t);
    let im = R::select(pos, b / two_t, t.copysign(b));
    Cx::new(R::select(zero, R::splat(0.0), re), R::select(zero, b, im))
}

/// 2×2 complex matrix [[a, b], [c, d]] per lane.
#[derive(Clone, Copy, Debug)]
pub struct Mat2<R> {
    pub a: Cx<R>,
    pub b: Cx<R>,
    pub c: Cx<R>,
    pub d: Cx<R>,
}

/// Complex 2-vector per lane.
#[derive(Clone, Copy, Debug)]
pub struct Vec2<R> {
    pub x: Cx<R>,
    pub y: Cx<R>,
}

impl<R: Real> Mat2<R> {
    #[inline(always)]
    pub fn new(a: Cx<R>, b: Cx<R>, c: Cx<R>, d: Cx<R>) -> Self {
        Mat2 { a, b, c, d }
    }
    #[inline(always)]
    pub fn identity() -> Self {
        let (o, z) = (Cx::real(1.0), Cx::zero());
        Mat2::new(o, z, z, o)
    }
    #[inline(always)]
    pub fn zero() -> Self {
        let z = Cx::zero();
        Mat2::new(z, z, z, z)
    }
    #[inline(always)]
    pub fn transpose(self) -> Self {
        Mat2::new(self.a, self.c, self.b, self.d)
    }
    /// T M T with T = diag(1, −1) (the mirror image x → −x in scaled DOFs).
    #[inline(always)]
    pub fn mirror(self) -> Self {
        Mat2::new(self.a, -self.b, -self.c, self.d)
    }
    #[inline(always)]
    pub fn mul(&self, o: &Self) -> Self {
        Mat2::new(
            self.a * o.a + self.b * o.c,
            self.a * o.b + self.b * o.d,
            self.c * o.a + self.d * o.c,
            self.c * o.b + self.d * o.d,
        )
    }
    #[inline(always)]
    pub fn mulv(&self, v: &Vec2<R>) -> Vec2<R> {
        Vec2 {
            x: self.a * v.x + self.b * v.y,
            y: self.c * v.x + self.d * v.y,
        }
    }
    #[inline(always)]
    pub fn add(&self, o: &Self) -> Self {
        Mat2::new(self.a + o.a, self.b + o.b, self.c + o.c, self.d + o.d)
    }
    #[inline(always)]
    pub fn sub(&self, o: &Self) -> Self {
        Mat2::new(self.a - o.a, self.b - o.b, self.c - o.c, self.d - o.d)
    }
    #[inline(always)]
    pub fn neg(&self) -> Self {
        Mat2::new(-self.a, -self.b, -self.c, -self.d)
    }
    #[inline(always)]
    pub fn scale(&self, s: Cx<R>) -> Self {
        Mat2::new(self.a * s, self.b * s, self.c * s, self.d * s)
    }
    /// Largest entry by L1 magnitude.
    #[inline(always)]
    pub fn max_abs(&self) -> R {
        self.a
            .l1_norm()
            .max(self.b.l1_norm())
            .max(self.c.l1_norm())
            .max(self.d.l1_norm())
    }
    #[inline(always)]
    pub fn is_finite(&self) -> R::Mask {
        self.a
            .is_finite()
            .and(self.b.is_finite())
            .and(self.c.is_finite())
            .and(self.d.is_finite())
    }
    /// Inverse and the lanes where it is numerically singular (the test of
    /// [`linalg::inv2`](super::linalg::inv2)).
    #[inline(always)]
    pub fn inv(&self) -> (Self, R::Mask) {
        let det = self.a * self.d - self.b * self.c;
        let scale = self.max_abs();
        let dl = det.l1_norm();
        let ok = dl.gt(R::splat(1e-300)).and(dl.gt(scale * scale * 1e-30));
        let inv = det.inv();
        (
            Mat2::new(self.d * inv, -self.b * inv, -self.c * inv, self.a * inv),
            ok.not(),
        )
    }
    /// `−self⁻¹ rhs` and the singular lanes.
    #[inline(always)]
    pub fn neg_solve(&self, rhs: &Self) -> (Self, R::Mask) {
        let (g, bad) = self.inv();
        (g.mul(rhs).neg(), bad)
    }
    /// Lane `i` as an nalgebra matrix.
    pub fn lane(&self, i: usize) -> super::linalg::M2 {
        super::linalg::M2::new(
            self.a.lane(i),
            self.b.lane(i),
            self.c.lane(i),
            self.d.lane(i),
        )
    }
    /// From an nalgebra matrix per lane.
    pub fn from_fn(mut f: impl FnMut(usize) -> super::linalg::M2) -> Self {
        let m: [super::linalg::M2; WIDTH] = std::array::from_fn(|i| {
            if i < R::LANES {
                f(i)
            } else {
                super::linalg::M2::zeros()
            }
        });
        Mat2::new(
            Cx::from_fn(|i| m[i][(0, 0)]),
            Cx::from_fn(|i| m[i][(0, 1)]),
            Cx::from_fn(|i| m[i][(1, 0)]),
            Cx::from_fn(|i| m[i][(1, 1)]),
        )
    }
}

/// Accumulates the lanes that failed, with the first reason.
#[derive(Clone, Copy, Debug)]
pub struct Failures<M> {
    pub lanes: M,
    pub first: Option<&'static str>,
}

impl<M: Mask> Failures<M> {
    pub fn none() -> Self {
        Failures {
            lanes: M::splat(false),
            first: None,
        }
    }

    /// Records the lanes `bad` for reason `what`.
    #[inline(always)]
    pub fn add(&mut self, bad: M, what: &'static str) {
        if bad.any() {
            self.lanes = self.lanes.or(bad);
            self.first.get_or_insert(what);
        }
    }

    pub fn any(&self) -> bool {
        self.lanes.any()
    }
}

/// Largest |x| (rad) [`sin_cos`] reduces itself: the quadrant count k = round(2x/π) stays
/// below 2²⁰, so k times the 33-bit head and second part of π/2 are exact products.
pub const SIN_COS_REDUCED_MAX: f64 = 1.0e6;

/// (sin x, cos x) per lane without libm calls (so that a batch vectorises): Cody–Waite
/// reduction x = kπ/2 + r with π/2 in three parts (fdlibm's `pio2_1`, `pio2_2`, `pio2_2t`;
/// the first two products are exact for |k| < 2²⁰, the subtraction of the head exact by
/// Sterbenz), then fdlibm's minimax kernels on |r| ≤ π/4 (< 1 ulp each). The reduced argument
/// is within about 1 ulp of π/4 of the exact one, so each result is within a few ulps
/// (absolute) of libm's `sin_cos` — tests/pem.rs, `polynomial_sin_cos_is_within_a_few_ulps_of_libm`.
/// Lanes with |x| > [`SIN_COS_REDUCED_MAX`] or not finite take libm's `sin`/`cos`. Every
/// lane is the same IEEE operations as the `f64` call (the module's rule).
#[inline(always)]
pub fn sin_cos<R: Real>(x: R) -> (R, R) {
    // Adding and subtracting 1.5·2⁵² rounds to the nearest integer (|v| < 2⁵¹).
    const ROUND: f64 = 6_755_399_441_055_744.0;
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
    const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
    const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
    const S: [f64; 6] = [
        -1.666_666_666_666_663_243_48e-1,
        8.333_333_333_322_489_461_24e-3,
        -1.984_126_982_985_794_931_34e-4,
        2.755_731_370_707_006_767_89e-6,
        -2.505_076_025_340_686_341_95e-8,
        1.589_690_995_211_550_102_21e-10,
    ];
    const C: [f64; 6] = [
        4.166_666_666_666_660_190_37e-2,
        -1.388_888_888_887_410_957_49e-3,
        2.480_158_728_947_672_941_78e-5,
        -2.755_731_435_139_066_330_35e-7,
        2.087_572_321_298_174_827_90e-9,
        -1.135_964_755_778_819_482_65e-11,
    ];
    let reduced = x.abs().le(R::splat(SIN_COS_REDUCED_MAX));
    // Out-of-range lanes are reduced as 0 (their result is replaced below).
    let xr = R::select(reduced, x, R::splat(0.0));
    let k = (xr * std::f64::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = ((xr - k * PIO2_1) - k * PIO2_2) - k * PIO2_2T;
    // Quadrant q = k mod 4 ∈ {0, 1, 2, 3} (k/4 − 3/8 rounds to ⌊k/4⌋; all exact).
    let q = k - (((k * 0.25 - 0.375) + ROUND) - ROUND) * 4.0;
    let z = r * r;
    let v = z * r;
    // fdlibm's S2 + z(S3 + z(S4 + z(S5 + z S6))) and r + v(S1 + z·that), in the same
    // operations (sums and products commute exactly).
    let ps = (((z * S[5] + S[4]) * z + S[3]) * z + S[2]) * z + S[1];
    let sin_r = r + v * (z * ps + S[0]);
    let pc = z * ((((((z * C[5]) + C[4]) * z + C[3]) * z + C[2]) * z + C[1]) * z + C[0]);
    let hz = z * 0.5;
    let w = R::splat(1.0) - hz;
    let cos_r = w + (((R::splat(1.0) - w) - hz) + z * pc);
    let one = q.eq(R::splat(1.0));
    let two = q.eq(R::splat(2.0));
    let three = q.eq(R::splat(3.0));
    let swap = one.or(three);
    let (s, c) = (R::select(swap, cos_r, sin_r), R::select(swap, sin_r, cos_r));
    let s = R::select(two.or(three), -s, s);
    let c = R::select(one.or(two), -c, c);
    if reduced.all() {
        (s, c)
    } else {
        (
            R::select(reduced, s, x.map(f64::sin)),
            R::select(reduced, c, x.map(f64::cos)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64 as C64;

    /// Every lane of an F4 kernel equals the f64 kernel bit for bit (same IEEE operations):
    /// complex product, quotient, inverse, square root and a 2×2 inverse, on values that
    /// exercise both branches of the square root and a singular matrix.
    #[test]
    fn lanes_round_like_scalars() {
        let vals = [
            C64::new(1.3, -0.7),
            C64::new(-2.5e7, 3.1e-3),
            C64::new(0.0, -4.0),
            C64::new(-1e-9, 0.0),
        ];
        let l = |k: usize| Cx::<F4>::from_fn(|i| vals[(i + k) % 4]);
        let s = |i: usize, k: usize| Cx::<f64>::splat(vals[(i + k) % 4]);
        let (a, b) = (l(0), l(1));
        let m = Mat2::new(l(0), l(1), l(2), l(3));
        let sing = Mat2::new(l(0), l(0), l(0), l(0));
        for i in 0..WIDTH {
            let (x, y) = (s(i, 0), s(i, 1));
            let bits = |z: C64| (z.re.to_bits(), z.im.to_bits());
            let same = |p: Cx<F4>, q: Cx<f64>| bits(p.lane(i)) == bits(q.lane(0));
            assert!(same(a * b, x * y));
            assert!(same(a / b, x / y));
            assert!(same(a.inv(), x.inv()));
            assert!(same(csqrt(a), csqrt(x)));
            let ms = Mat2::new(s(i, 0), s(i, 1), s(i, 2), s(i, 3));
            let ((g, bad), (gs, bads)) = (m.inv(), ms.inv());
            assert_eq!(bad.lane(i), bads);
            assert!(same(g.a, gs.a) && same(g.d, gs.d));
            assert!(sing.inv().1.lane(i));
        }
        // The algebraic square root against num-complex's polar one.
        for e in -30..30 {
            for k in 0..16 {
                let ang = std::f64::consts::PI * (k as f64 / 8.0 - 1.0) + 1e-3;
                let z = C64::from_polar(10f64.powi(e) * 1.7, ang);
                let (p, q) = (csqrt(Cx::<f64>::splat(z)).lane(0), z.sqrt());
                assert!((p - q).norm() <= 4.0 * f64::EPSILON * q.norm(), "{z}");
            }
        }
    }
}
