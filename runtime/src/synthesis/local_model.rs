//! The Apkarian–Noll local model over several active peaks ("Nonsmooth H∞ synthesis",
//! IEEE TAC 2006): a first-order model of `φ = max_k φ_k` built from cutting planes at
//! several frequencies, requirements and scenarios, minimised with a proximal term.
//!
//! Each plane `k` is `φ_k(θ + d) ≈ v_k + g_kᵀ d`, where `v_k = w σ_max(T(jω_k))` at a
//! frequency `ω_k` (a local maximum of `σ_max` on a frequency grid, or the exact H∞ peak),
//! `g_k` its gradient at that fixed frequency (through the singular vectors, as in
//! `objective.rs`), and `w` the weight of its requirement. The tangent program
//! ```text
//!   min_d  max_k (v_k + g_kᵀ d) + (δ/2) ‖d‖²
//! ```
//! is solved through its dual, a concave QP over the simplex,
//! `max_{λ ∈ Δ} λᵀv − (1/2δ) ‖Gλ‖²`, by accelerated projected gradient (the problem is
//! tiny: a few dozen planes); then `d = −G λ / δ`. With every plane at the same value
//! this is the steepest-descent direction of the convex hull of the active gradients (the
//! min-norm element), which is what a single-peak gradient misses at a kink.

/// One cutting plane `v + gᵀ d`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Plane {
    pub value: f64,
    pub grad: Vec<f64>,
}

/// Euclidean projection onto the probability simplex (sort-based).
fn project_simplex(x: &mut [f64]) {
    let mut u: Vec<f64> = x.to_vec();
    u.sort_by(|a, b| b.total_cmp(a));
    let mut cum = 0.0;
    let mut theta = 0.0;
    for (i, &ui) in u.iter().enumerate() {
        cum += ui;
        let t = (cum - 1.0) / (i as f64 + 1.0);
        if ui - t > 0.0 {
            theta = t;
        }
    }
    for xi in x.iter_mut() {
        *xi = (*xi - theta).max(0.0);
    }
}

/// The step `d` of the tangent program with proximal weight `delta > 0`, and the model's
/// value `max_k (v_k + g_kᵀ d)` at it (without the proximal term).
pub(crate) fn tangent_step(planes: &[Plane], delta: f64) -> (Vec<f64>, f64) {
    let k = planes.len();
    let n = planes.first().map_or(0, |p| p.grad.len());
    if k == 0 || n == 0 {
        return (vec![0.0; n], f64::NEG_INFINITY);
    }
    let q: Vec<f64> = (0..k * k)
        .map(|ij| {
            let (i, j) = (ij / k, ij % k);
            planes[i]
                .grad
                .iter()
                .zip(&planes[j].grad)
                .map(|(a, b)| a * b)
                .sum()
        })
        .collect();
    let lam = simplex_dual(planes, &q, delta);
    let mut d = vec![0.0; n];
    for (l, p) in lam.iter().zip(planes) {
        if *l != 0.0 {
            for (di, gi) in d.iter_mut().zip(&p.grad) {
                *di -= l * gi / delta;
            }
        }
    }
    let model = model_value(planes, &d);
    (d, model)
}

/// The step of the tangent program in the metric of a positive definite `h` (`n × n`,
/// row-major: BFGS's inverse-Hessian estimate) instead of `(δ/2) ‖d‖²`:
/// ```text
///   min_d  max_k (v_k + g_kᵀ d) + (1/2) dᵀ h⁻¹ d,
/// ```
/// whose dual is `max_{λ ∈ Δ} λᵀv − (1/2) λᵀ (Gᵀ h G) λ`, `d = −h G λ` (the SQP step of a
/// finite minimax with a quasi-Newton Hessian, as MATLAB's `fminimax`). With one plane it
/// is BFGS's own step `−h g`. Returns `d`, the model's value at it, and `λ`.
pub(crate) fn metric_step(planes: &[Plane], h: &[f64]) -> (Vec<f64>, f64, Vec<f64>) {
    let k = planes.len();
    let n = planes.first().map_or(0, |p| p.grad.len());
    if k == 0 || n == 0 || h.len() != n * n {
        return (vec![0.0; n], f64::NEG_INFINITY, vec![0.0; k]);
    }
    let hg: Vec<Vec<f64>> = planes
        .iter()
        .map(|p| {
            (0..n)
                .map(|i| (0..n).map(|j| h[i * n + j] * p.grad[j]).sum())
                .collect()
        })
        .collect();
    let q: Vec<f64> = (0..k * k)
        .map(|ij| {
            let (i, j) = (ij / k, ij % k);
            planes[i].grad.iter().zip(&hg[j]).map(|(a, b)| a * b).sum()
        })
        .collect();
    let lam = simplex_dual(planes, &q, 1.0);
    let mut d = vec![0.0; n];
    for (l, hgk) in lam.iter().zip(&hg) {
        if *l != 0.0 {
            for (di, x) in d.iter_mut().zip(hgk) {
                *di -= l * x;
            }
        }
    }
    let model = model_value(planes, &d);
    (d, model, lam)
}

/// `max_k (v_k + g_kᵀ d)`.
fn model_value(planes: &[Plane], d: &[f64]) -> f64 {
    planes
        .iter()
        .map(|p| p.value + p.grad.iter().zip(d).map(|(a, b)| a * b).sum::<f64>())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The maximiser over the simplex of `λᵀv − (1/2δ) λᵀQλ` (`Q` the `k × k` Gram matrix of
/// the planes' gradients in the step's metric), by accelerated projected gradient from
/// the best plane.
fn simplex_dual(planes: &[Plane], q: &[f64], delta: f64) -> Vec<f64> {
    let k = planes.len();
    let vmax = planes
        .iter()
        .map(|p| p.value)
        .fold(f64::NEG_INFINITY, f64::max);
    let v: Vec<f64> = planes.iter().map(|p| p.value - vmax).collect();
    let trace: f64 = (0..k).map(|i| q[i * k + i]).sum();
    let lip = (trace / delta).max(1e-300);
    let step = 1.0 / lip;
    // Start at the best plane.
    let mut lam = vec![0.0; k];
    let best = (0..k).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
    lam[best] = 1.0;
    let mut y = lam.clone();
    let mut t = 1.0_f64;
    for _ in 0..3000 {
        // ascent step on h(λ) = λᵀv − (1/2δ) λᵀQλ at y
        let mut z: Vec<f64> = (0..k)
            .map(|i| {
                let qy: f64 = (0..k).map(|j| q[i * k + j] * y[j]).sum();
                y[i] + step * (v[i] - qy / delta)
            })
            .collect();
        project_simplex(&mut z);
        let t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
        let diff: f64 = z.iter().zip(&lam).map(|(a, b)| (a - b).abs()).sum();
        y = z
            .iter()
            .zip(&lam)
            .map(|(zi, li)| zi + ((t - 1.0) / t_next) * (zi - li))
            .collect();
        lam = z;
        t = t_next;
        if diff < 1e-13 {
            break;
        }
    }
    lam
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_active_planes_give_the_min_norm_direction() {
        // φ(d) = max(1 + d₀ + d₁, 1 − d₀ + d₁): the min-norm element of the hull is (0, 1).
        let planes = vec![
            Plane {
                value: 1.0,
                grad: vec![1.0, 1.0],
            },
            Plane {
                value: 1.0,
                grad: vec![-1.0, 1.0],
            },
        ];
        let (d, model) = tangent_step(&planes, 10.0);
        assert!(d[0].abs() < 1e-9 && (d[1] + 0.1).abs() < 1e-9, "{d:?}");
        assert!((model - 0.9).abs() < 1e-9);
    }

    #[test]
    fn an_inactive_plane_is_ignored_for_a_short_step() {
        let planes = vec![
            Plane {
                value: 1.0,
                grad: vec![2.0, 0.0],
            },
            Plane {
                value: 0.0,
                grad: vec![-5.0, 0.0],
            },
        ];
        // Unconstrained by the second plane: d = −g/δ = (−0.02, 0), model 0.96.
        let (d, model) = tangent_step(&planes, 100.0);
        assert!((d[0] + 0.02).abs() < 1e-9, "{d:?}");
        assert!((model - 0.96).abs() < 1e-9);
    }

    /// The primal of [`metric_step`]: `max_k (v_k + g_kᵀ d) + (1/2) dᵀ h⁻¹ d` (`hinv` given).
    fn primal(planes: &[Plane], hinv: &[f64], d: &[f64]) -> f64 {
        let n = d.len();
        let quad: f64 = (0..n)
            .map(|i| d[i] * (0..n).map(|j| hinv[i * n + j] * d[j]).sum::<f64>())
            .sum();
        model_value(planes, d) + 0.5 * quad
    }

    #[test]
    fn metric_step_with_one_plane_is_the_quasi_newton_step() {
        let planes = vec![Plane {
            value: 2.0,
            grad: vec![1.0, -2.0],
        }];
        let h = vec![2.0, 0.5, 0.5, 1.0];
        let (d, model, lam) = metric_step(&planes, &h);
        // d = −h g = −(2·1 + 0.5·(−2), 0.5·1 + 1·(−2)) = (−1, 1.5)
        assert!(
            (d[0] + 1.0).abs() < 1e-12 && (d[1] - 1.5).abs() < 1e-12,
            "{d:?}"
        );
        assert!((model - (2.0 - 1.0 - 3.0)).abs() < 1e-12);
        assert_eq!(lam, vec![1.0]);
    }

    #[test]
    fn metric_step_in_the_scaled_identity_is_the_tangent_step() {
        let planes = vec![
            Plane {
                value: 1.0,
                grad: vec![1.0, 1.0, 0.5],
            },
            Plane {
                value: 0.98,
                grad: vec![-1.0, 1.0, 0.0],
            },
            Plane {
                value: 0.7,
                grad: vec![0.0, -3.0, 1.0],
            },
        ];
        let delta = 7.0;
        let h: Vec<f64> = (0..9)
            .map(|ij| if ij % 4 == 0 { 1.0 / delta } else { 0.0 })
            .collect();
        let (d1, m1) = tangent_step(&planes, delta);
        let (d2, m2, _) = metric_step(&planes, &h);
        for (a, b) in d1.iter().zip(&d2) {
            assert!((a - b).abs() < 1e-9, "{d1:?} vs {d2:?}");
        }
        assert!((m1 - m2).abs() < 1e-9);
    }

    #[test]
    fn metric_step_minimises_its_primal() {
        // A kink between two planes in a skewed metric: no small move of the step lowers
        // the primal, and the step decreases the model.
        let planes = vec![
            Plane {
                value: 1.0,
                grad: vec![2.0, 1.0],
            },
            Plane {
                value: 0.99,
                grad: vec![-1.0, 1.5],
            },
            Plane {
                value: 0.5,
                grad: vec![0.3, -4.0],
            },
        ];
        // h = [[1, 0.6], [0.6, 0.5]] (positive definite), h⁻¹ = [[0.5, −0.6], [−0.6, 1]]/0.14.
        let h = vec![1.0, 0.6, 0.6, 0.5];
        let det = 1.0 * 0.5 - 0.36;
        let hinv = vec![0.5 / det, -0.6 / det, -0.6 / det, 1.0 / det];
        let (d, model, lam) = metric_step(&planes, &h);
        assert!(model < 1.0, "model {model}");
        assert!((lam.iter().sum::<f64>() - 1.0).abs() < 1e-12 && lam.iter().all(|l| *l >= 0.0));
        let best = primal(&planes, &hinv, &d);
        for k in 0..64 {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            for r in [1e-4, 1e-3, 1e-2] {
                let e = [d[0] + r * a.cos(), d[1] + r * a.sin()];
                assert!(
                    primal(&planes, &hinv, &e) >= best - 1e-10,
                    "{e:?} lowers the primal below {best}"
                );
            }
        }
    }

    #[test]
    fn simplex_projection() {
        let mut x = vec![0.5, 2.0, -1.0];
        project_simplex(&mut x);
        assert_eq!(x, vec![0.0, 1.0, 0.0]);
        let mut y = vec![0.3, 0.3, 0.3];
        project_simplex(&mut y);
        assert!(y.iter().all(|v| (v - 1.0 / 3.0).abs() < 1e-15));
    }
}
