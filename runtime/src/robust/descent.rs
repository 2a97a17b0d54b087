//! The minimiser of the D,G scaling objectives: BFGS with a weak-Wolfe bisection line
//! search (Lewis–Overton, for the non-smooth `λ_max`), on a dense inverse Hessian or, for
//! long repeated blocks, a limited-memory one.

use super::RobustError;
use crate::LtiError;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Above this many parameters the scaling optimiser keeps a limited-memory inverse
/// Hessian (L-BFGS, the last [`LBFGS_MEMORY`] pairs) instead of the dense one: the full
/// scalings of FIREBall have 6944 parameters, whose dense matrix (385 MB) cost more per
/// iteration than the objective.
pub(crate) const DENSE_BFGS_LIMIT: usize = 1000;

/// Pairs kept by the limited-memory inverse Hessian.
const LBFGS_MEMORY: usize = 30;

/// The BFGS inverse-Hessian approximation, dense or limited-memory.
enum InverseHessian {
    /// Row-major `n × n`; `first` until the first update scales it.
    Dense { h: Vec<f64>, n: usize, first: bool },
    /// The last pairs `(s, y, 1/sᵀy)` and the initial scaling `sᵀy / yᵀy` of the newest.
    Limited {
        pairs: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)>,
        gamma: f64,
    },
}

impl InverseHessian {
    fn new(n: usize) -> Self {
        if n > DENSE_BFGS_LIMIT {
            Self::Limited {
                pairs: std::collections::VecDeque::new(),
                gamma: 1.0,
            }
        } else {
            let mut h = Self::Dense {
                h: vec![0.0; n * n],
                n,
                first: true,
            };
            h.reset();
            h
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Dense { h, n, first } => {
                h.iter_mut().for_each(|v| *v = 0.0);
                for i in 0..*n {
                    h[i * *n + i] = 1.0;
                }
                *first = true;
            }
            Self::Limited { pairs, gamma } => {
                pairs.clear();
                *gamma = 1.0;
            }
        }
    }

    /// `H g`.
    fn apply(&self, g: &[f64]) -> Vec<f64> {
        match self {
            Self::Dense { h, n, .. } => (0..*n).map(|i| dot(&h[i * n..(i + 1) * n], g)).collect(),
            Self::Limited { pairs, gamma } => {
                // The two-loop recursion (Nocedal & Wright, Algorithm 7.4).
                let mut q = g.to_vec();
                let mut alpha = vec![0.0; pairs.len()];
                for (k, (s, y, rho)) in pairs.iter().enumerate().rev() {
                    alpha[k] = rho * dot(s, &q);
                    q.iter_mut()
                        .zip(y)
                        .for_each(|(qi, yi)| *qi -= alpha[k] * yi);
                }
                q.iter_mut().for_each(|v| *v *= *gamma);
                for (k, (s, y, rho)) in pairs.iter().enumerate() {
                    let beta = rho * dot(y, &q);
                    q.iter_mut()
                        .zip(s)
                        .for_each(|(qi, si)| *qi += (alpha[k] - beta) * si);
                }
                q
            }
        }
    }

    /// The update with `s = Δx`, `y = Δg`, `sᵀy > 0`.
    fn update(&mut self, s: Vec<f64>, y: Vec<f64>, sy: f64) {
        match self {
            Self::Dense { h, n, first } => {
                let n = *n;
                if *first {
                    let scale = sy / dot(&y, &y);
                    h.iter_mut().for_each(|v| *v *= scale);
                    *first = false;
                }
                // H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ.
                let rho = 1.0 / sy;
                let hy: Vec<f64> = (0..n).map(|i| dot(&h[i * n..(i + 1) * n], &y)).collect();
                let yhy = dot(&y, &hy);
                for i in 0..n {
                    for j in 0..n {
                        h[i * n + j] += -rho * (s[i] * hy[j] + hy[i] * s[j])
                            + (rho * rho * yhy + rho) * s[i] * s[j];
                    }
                }
            }
            Self::Limited { pairs, gamma } => {
                *gamma = sy / dot(&y, &y);
                if pairs.len() == LBFGS_MEMORY {
                    pairs.pop_front();
                }
                pairs.push_back((s, y, 1.0 / sy));
            }
        }
    }
}

/// BFGS with a weak-Wolfe bisection line search (Lewis–Overton) on `f`, which returns the
/// value and gradient, or `None` outside the feasible set. Coordinates with `free[i] =
/// false` stay fixed. `x0` must be feasible. Stops once the value is at most `stop`.
/// Returns the best point and value.
pub(crate) fn minimise<F>(
    mut f: F,
    x0: Vec<f64>,
    free: &[bool],
    max_iter: usize,
    stop: f64,
) -> Result<(Vec<f64>, f64), RobustError>
where
    F: FnMut(&[f64]) -> Result<Option<(f64, Vec<f64>)>, RobustError>,
{
    let n = x0.len();
    let mask = |g: &mut Vec<f64>| {
        for (gi, &fr) in g.iter_mut().zip(free) {
            if !fr {
                *gi = 0.0;
            }
        }
    };
    let Some((mut fx, mut g)) = f(&x0)? else {
        return Err(RobustError::Lti(LtiError::InvalidArgument(
            "scaling optimiser started at an infeasible point".into(),
        )));
    };
    mask(&mut g);
    let mut x = x0;
    let mut h = InverseHessian::new(n);
    let mut stall = 0;
    let (c1, c2) = (1e-4, 0.9);
    for _ in 0..max_iter {
        if fx <= stop {
            break;
        }
        let gnorm = dot(&g, &g).sqrt();
        if gnorm <= 1e-14 * fx.abs().max(1e-300) || gnorm == 0.0 {
            break;
        }
        let mut p: Vec<f64> = h.apply(&g).iter().map(|v| -v).collect();
        let mut gp = dot(&g, &p);
        if gp >= 0.0 {
            h.reset();
            p = g.iter().map(|v| -v).collect();
            gp = -gnorm * gnorm;
        }
        // Weak Wolfe line search.
        let (mut lo, mut hi, mut t) = (0.0_f64, f64::INFINITY, 1.0_f64);
        let mut accepted: Option<(Vec<f64>, f64, Vec<f64>)> = None;
        let mut armijo: Option<(Vec<f64>, f64, Vec<f64>)> = None;
        for _ in 0..50 {
            let xt: Vec<f64> = x.iter().zip(&p).map(|(xi, pi)| xi + t * pi).collect();
            match f(&xt)? {
                Some((ft, mut gt)) if ft.is_finite() && ft <= fx + c1 * t * gp => {
                    mask(&mut gt);
                    if dot(&gt, &p) < c2 * gp {
                        lo = t;
                        armijo = Some((xt, ft, gt));
                    } else {
                        accepted = Some((xt, ft, gt));
                        break;
                    }
                }
                _ => hi = t,
            }
            t = if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                2.0 * lo
            };
            if hi.is_finite() && hi - lo <= 1e-15 * hi {
                break;
            }
        }
        let Some((xt, ft, gt)) = accepted.or(armijo) else {
            break;
        };
        let s: Vec<f64> = xt.iter().zip(&x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-14 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() && sy > 0.0 {
            h.update(s, y, sy);
        }
        let decrease = fx - ft;
        x = xt;
        fx = ft;
        g = gt;
        if decrease <= 1e-12 * fx.abs().max(1e-300) {
            stall += 1;
            if stall >= 4 {
                break;
            }
        } else {
            stall = 0;
        }
    }
    Ok((x, fx))
}
