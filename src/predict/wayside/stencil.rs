//! The sensor's complex pseudo response on the coarse time grid for one frequency:
//! ã(t_m) = Σ_j Σ_q g_jq H_row[b_j + q + m·stride] (4-point Lagrange stencil per wheel,
//! g_jq = −ω² P̃_j w_q, f32 like the table).
//!
//! Two forms with the same IEEE operations in the same order per output, hence equal bit for
//! bit: [`stencil_sums_reference`], the straightforward strided loop over the interleaved
//! table row, and [`StencilScratch::sums`], which first splits the row into `stride`
//! contiguous real and imaginary sub-rows (table index r + i·stride → sub-row r, element i),
//! so every wheel's stencil becomes four contiguous f32 streams the compiler vectorises
//! (AVX2 where the processor has it: 8 lanes, no fused multiply–add, so the same roundings).

use num_complex::Complex32;

/// One wheel's stencil on the coarse grid: the table index of its first node at grid time
/// `lo` (`b0`), the grid times `lo..hi` its stencil reaches inside the table, and its
/// coefficients g_q.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WheelStencil {
    pub b0: usize,
    pub lo: usize,
    pub hi: usize,
    pub g: [Complex32; 4],
}

/// acc[m] += Σ_q g_q row[b0 + (m − lo)·stride + q] for every wheel, m in lo..hi — the
/// straightforward form (reference of the fast path).
pub(crate) fn stencil_sums_reference(
    row: &[Complex32],
    stride: usize,
    wheels: &[WheelStencil],
    acc: &mut [Complex32],
) {
    for w in wheels {
        let g = w.g;
        for (k, a) in acc[w.lo..w.hi].iter_mut().enumerate() {
            let b = w.b0 + k * stride;
            *a += g[0] * row[b] + g[1] * row[b + 1] + g[2] * row[b + 2] + g[3] * row[b + 3];
        }
    }
}

/// Buffers of the fast form, reused from frequency to frequency.
#[derive(Default)]
pub(crate) struct StencilScratch {
    sub_re: Vec<f32>,
    sub_im: Vec<f32>,
    sub_len: usize,
    pub acc_re: Vec<f32>,
    pub acc_im: Vec<f32>,
}

impl StencilScratch {
    /// `acc_re`, `acc_im` (length `m_count`) = the sums of [`stencil_sums_reference`]
    /// started from zero, bit for bit.
    pub fn sums(
        &mut self,
        row: &[Complex32],
        stride: usize,
        wheels: &[WheelStencil],
        m_count: usize,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            unsafe { self.sums_avx2(row, stride, wheels, m_count) };
            return;
        }
        self.sums_generic(row, stride, wheels, m_count);
    }

    /// [`sums_generic`](Self::sums_generic) compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn sums_avx2(
        &mut self,
        row: &[Complex32],
        stride: usize,
        wheels: &[WheelStencil],
        m_count: usize,
    ) {
        self.sums_generic(row, stride, wheels, m_count);
    }

    #[inline(always)]
    fn sums_generic(
        &mut self,
        row: &[Complex32],
        stride: usize,
        wheels: &[WheelStencil],
        m_count: usize,
    ) {
        let sub_len = row.len().div_ceil(stride);
        self.sub_len = sub_len;
        self.sub_re.clear();
        self.sub_re.resize(stride * sub_len, 0.0);
        self.sub_im.clear();
        self.sub_im.resize(stride * sub_len, 0.0);
        for (idx, h) in row.iter().enumerate() {
            let at = (idx % stride) * sub_len + idx / stride;
            self.sub_re[at] = h.re;
            self.sub_im[at] = h.im;
        }
        self.acc_re.clear();
        self.acc_re.resize(m_count, 0.0);
        self.acc_im.clear();
        self.acc_im.resize(m_count, 0.0);
        for w in wheels {
            let len = w.hi - w.lo;
            if len == 0 {
                continue;
            }
            let start = |q: usize| {
                let idx = w.b0 + q;
                (idx % stride) * sub_len + idx / stride
            };
            let (s0, s1, s2, s3) = (start(0), start(1), start(2), start(3));
            let r0 = &self.sub_re[s0..s0 + len];
            let i0 = &self.sub_im[s0..s0 + len];
            let r1 = &self.sub_re[s1..s1 + len];
            let i1 = &self.sub_im[s1..s1 + len];
            let r2 = &self.sub_re[s2..s2 + len];
            let i2 = &self.sub_im[s2..s2 + len];
            let r3 = &self.sub_re[s3..s3 + len];
            let i3 = &self.sub_im[s3..s3 + len];
            let ar = &mut self.acc_re[w.lo..w.hi];
            let ai = &mut self.acc_im[w.lo..w.hi];
            let [g0, g1, g2, g3] = w.g;
            for k in 0..len {
                // The operations of Complex32 `g·h` and of the reference's left-to-right sum.
                let z0r = g0.re * r0[k] - g0.im * i0[k];
                let z0i = g0.re * i0[k] + g0.im * r0[k];
                let z1r = g1.re * r1[k] - g1.im * i1[k];
                let z1i = g1.re * i1[k] + g1.im * r1[k];
                let z2r = g2.re * r2[k] - g2.im * i2[k];
                let z2i = g2.re * i2[k] + g2.im * r2[k];
                let z3r = g3.re * r3[k] - g3.im * i3[k];
                let z3i = g3.re * i3[k] + g3.im * r3[k];
                ar[k] += ((z0r + z1r) + z2r) + z3r;
                ai[k] += ((z0i + z1i) + z2i) + z3i;
            }
        }
    }
}
