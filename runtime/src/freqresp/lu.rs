//! The LU factorisation of `jωI − H` for an upper Hessenberg `H` and its solves, the kernel
//! of the frequency evaluator ([`super::FrequencyEvaluator`]): Gaussian elimination with
//! partial pivoting between adjacent rows (one subdiagonal entry per column), O(n²) per
//! frequency, with the solves of `(jωI − H) x = r` and of the transposed `(jωI − H)ᵀ x = r`,
//! each O(n²) per right-hand side. Real and imaginary parts are stored apart so that the
//! loops vectorise.

use faer::c64;

use crate::LtiError;

/// LU factors of `jωI − H` (Hessenberg, partial pivoting between adjacent rows).
///
/// The triangular factor is stored with its real and imaginary parts apart, so that every
/// loop of the factorisation and of the solves runs over contiguous `f64` slices that the
/// compiler vectorises.
#[derive(Debug, Clone)]
pub(crate) struct HessenbergLu {
    n: usize,
    /// Upper triangular factor, row-major `n × n` (only `j ≥ i` is meaningful): real parts.
    u_re: Vec<f64>,
    /// Imaginary parts of the upper triangular factor.
    u_im: Vec<f64>,
    /// `swap[k]`: rows `k` and `k + 1` were exchanged at step `k`.
    swap: Vec<bool>,
    /// Multiplier of step `k` (row `k + 1` −= `mult[k]` · row `k`).
    mult: Vec<c64>,
}

/// `(Σ aᵣ xᵣ − aᵢ xᵢ, Σ aᵣ xᵢ + aᵢ xᵣ)`, the complex dot product `Σ a x` of planar vectors,
/// with four running sums per part.
fn planar_dot(ar: &[f64], ai: &[f64], xr: &[f64], xi: &[f64]) -> (f64, f64) {
    let mut re = [0.0_f64; 4];
    let mut im = [0.0_f64; 4];
    let chunks = ar.len() / 4;
    for c in 0..chunks {
        let o = 4 * c;
        for k in 0..4 {
            let (a, b, x, y) = (ar[o + k], ai[o + k], xr[o + k], xi[o + k]);
            re[k] += a * x - b * y;
            im[k] += a * y + b * x;
        }
    }
    let (mut tr, mut ti) = (
        (re[0] + re[1]) + (re[2] + re[3]),
        (im[0] + im[1]) + (im[2] + im[3]),
    );
    for k in 4 * chunks..ar.len() {
        let (a, b, x, y) = (ar[k], ai[k], xr[k], xi[k]);
        tr += a * x - b * y;
        ti += a * y + b * x;
    }
    (tr, ti)
}

/// `x −= s · a` for planar vectors `x`, `a` and a complex scalar `s`.
fn planar_axpy(xr: &mut [f64], xi: &mut [f64], s: c64, ar: &[f64], ai: &[f64]) {
    for (((x, y), &a), &b) in xr.iter_mut().zip(xi.iter_mut()).zip(ar).zip(ai) {
        *x -= s.re * a - s.im * b;
        *y -= s.re * b + s.im * a;
    }
}

impl HessenbergLu {
    /// Factorises `jωI − H` for the row-major upper Hessenberg `h` (`n × n`, entries below
    /// the subdiagonal not read) of ∞-norm `hnorm`; [`LtiError::Singular`] if `jω` is
    /// (numerically) an eigenvalue of `H`, a pole on the imaginary axis.
    pub(crate) fn new(h: &[f64], n: usize, hnorm: f64, omega: f64) -> Result<Self, LtiError> {
        if !omega.is_finite() {
            return Err(LtiError::InvalidArgument(format!(
                "frequency response at non-finite ω = {omega}"
            )));
        }
        let mut u_re = vec![0.0; n * n];
        let mut u_im = vec![0.0; n * n];
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                u_re[i * n + j] = -h[i * n + j];
            }
            u_im[i * n + i] = omega;
        }
        let norm = |re: f64, im: f64| re.hypot(im);
        let mut swap = vec![false; n];
        let mut mult = vec![c64::new(0.0, 0.0); n];
        for k in 0..n.saturating_sub(1) {
            let (top, below) = (k * n, (k + 1) * n);
            if norm(u_re[below + k], u_im[below + k]) > norm(u_re[top + k], u_im[top + k]) {
                for j in k..n {
                    u_re.swap(top + j, below + j);
                    u_im.swap(top + j, below + j);
                }
                swap[k] = true;
            }
            let piv = c64::new(u_re[top + k], u_im[top + k]);
            if piv == c64::new(0.0, 0.0) {
                continue; // the subdiagonal is zero too: nothing to eliminate
            }
            let l = c64::new(u_re[below + k], u_im[below + k]) / piv;
            mult[k] = l;
            u_re[below + k] = 0.0;
            u_im[below + k] = 0.0;
            let (head_re, tail_re) = u_re.split_at_mut(below);
            let (head_im, tail_im) = u_im.split_at_mut(below);
            planar_axpy(
                &mut tail_re[k + 1..n],
                &mut tail_im[k + 1..n],
                l,
                &head_re[top + k + 1..top + n],
                &head_im[top + k + 1..top + n],
            );
        }
        let tiny = 4.0 * f64::EPSILON * (n as f64) * (hnorm + omega.abs()).max(f64::MIN_POSITIVE);
        for k in 0..n {
            let ukk = norm(u_re[k * n + k], u_im[k * n + k]);
            if ukk.is_nan() || ukk <= tiny {
                return Err(LtiError::Singular {
                    context: "resolvent (jωI − A)".into(),
                    detail: format!(
                        "ω = {omega} rad/s is (numerically) a pole on the imaginary axis"
                    ),
                });
            }
        }
        Ok(HessenbergLu {
            n,
            u_re,
            u_im,
            swap,
            mult,
        })
    }

    /// Solves `(jωI − H) x = r` in place for one planar right-hand side.
    fn solve_planar(&self, xr: &mut [f64], xi: &mut [f64]) {
        let n = self.n;
        for k in 0..n.saturating_sub(1) {
            if self.swap[k] {
                xr.swap(k, k + 1);
                xi.swap(k, k + 1);
            }
            let l = self.mult[k];
            let v = c64::new(xr[k], xi[k]);
            let d = l * v;
            xr[k + 1] -= d.re;
            xi[k + 1] -= d.im;
        }
        for i in (0..n).rev() {
            let (rr, ri) = (
                &self.u_re[i * n..(i + 1) * n],
                &self.u_im[i * n..(i + 1) * n],
            );
            let (sr, si) = planar_dot(&rr[i + 1..], &ri[i + 1..], &xr[i + 1..], &xi[i + 1..]);
            let s = c64::new(xr[i] - sr, xi[i] - si) / c64::new(rr[i], ri[i]);
            xr[i] = s.re;
            xi[i] = s.im;
        }
    }

    /// Solves the transposed system `(jωI − H)ᵀ x = r` (transpose, not conjugate
    /// transpose) in place for one planar right-hand side.
    ///
    /// With `E (jωI − H) = U` (the row operations `E` of the factorisation),
    /// `(jωI − H)ᵀ = Uᵀ E⁻ᵀ`: forward substitution with `Uᵀ` (row `j` of `U` is contiguous,
    /// so each step is an axpy), then `x = Eᵀ z`, the elementary operations transposed in
    /// reverse order.
    fn solve_transpose_planar(&self, zr: &mut [f64], zi: &mut [f64]) {
        let n = self.n;
        for j in 0..n {
            let (rr, ri) = (
                &self.u_re[j * n..(j + 1) * n],
                &self.u_im[j * n..(j + 1) * n],
            );
            let zj = c64::new(zr[j], zi[j]) / c64::new(rr[j], ri[j]);
            zr[j] = zj.re;
            zi[j] = zj.im;
            let (tr, ti) = (&mut zr[j + 1..], &mut zi[j + 1..]);
            planar_axpy(tr, ti, zj, &rr[j + 1..], &ri[j + 1..]);
        }
        for s in (0..n.saturating_sub(1)).rev() {
            let next = c64::new(zr[s + 1], zi[s + 1]);
            let d = self.mult[s] * next;
            zr[s] -= d.re;
            zi[s] -= d.im;
            if self.swap[s] {
                zr.swap(s, s + 1);
                zi.swap(s, s + 1);
            }
        }
    }

    /// Solves `(jωI − H) X = R` in place; `rhs` is row-major `n × r`.
    pub(crate) fn solve_in_place(&self, rhs: &mut [c64], r: usize) {
        let n = self.n;
        debug_assert_eq!(rhs.len(), n * r);
        let (mut xr, mut xi) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..r {
            for k in 0..n {
                xr[k] = rhs[k * r + c].re;
                xi[k] = rhs[k * r + c].im;
            }
            self.solve_planar(&mut xr, &mut xi);
            for k in 0..n {
                rhs[k * r + c] = c64::new(xr[k], xi[k]);
            }
        }
    }

    /// Solves `(jωI − H)ᵀ x = r` in place for each of the `k` right-hand sides stored one
    /// after the other (`rhs[c n .. (c + 1) n]` is right-hand side `c`).
    pub(crate) fn solve_transpose_in_place(&self, rhs: &mut [c64], k: usize) {
        let n = self.n;
        debug_assert_eq!(rhs.len(), n * k);
        let (mut zr, mut zi) = (vec![0.0; n], vec![0.0; n]);
        for z in rhs.chunks_exact_mut(n.max(1)).take(k) {
            for (i, v) in z.iter().enumerate() {
                zr[i] = v.re;
                zi[i] = v.im;
            }
            self.solve_transpose_planar(&mut zr, &mut zi);
            for (i, v) in z.iter_mut().enumerate() {
                *v = c64::new(zr[i], zi[i]);
            }
        }
    }
}
