//! The map `θ ↦ p` of a [`super::BlockKind::Scalar`] block: logistic in `ln p` between
//! positive bounds, logistic between other finite bounds, exponential against one bound,
//! the identity without bounds; and its inverse for a starting value.

/// The logistic function `σ(x) = 1/(1 + e^{−x})`.
fn logistic(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// The inverse of [`logistic`] on `(0, 1)`.
fn logit(y: f64) -> f64 {
    (y / (1.0 - y)).ln()
}

/// How far inside its range a scalar that starts at a bound starts (a fraction of the
/// range: in `ln p` for a positive bounded scalar). A tuned value that reached its bound and
/// was written back (e.g. `tau = 1 ms in [1 ms, 1 s]`) is so a valid start.
pub(crate) const BOUND_START_FRACTION: f64 = 1e-6;

/// The scalar map `θ ↦ p` of a [`BlockKind::Scalar`].
#[derive(Debug, Clone, Copy)]
pub(super) enum ScalarMap {
    LogBounded { l: f64, u: f64 },
    Bounded { lo: f64, hi: f64 },
    Lower { lo: f64 },
    Upper { hi: f64 },
    Free,
}

impl ScalarMap {
    pub(super) fn new(lower: f64, upper: f64) -> Self {
        match (lower.is_finite(), upper.is_finite()) {
            (true, true) if lower > 0.0 => ScalarMap::LogBounded {
                l: lower.ln(),
                u: upper.ln(),
            },
            (true, true) => ScalarMap::Bounded {
                lo: lower,
                hi: upper,
            },
            (true, false) => ScalarMap::Lower { lo: lower },
            (false, true) => ScalarMap::Upper { hi: upper },
            (false, false) => ScalarMap::Free,
        }
    }
    /// `(p, dp/dθ)`.
    pub(super) fn value(self, theta: f64) -> (f64, f64) {
        match self {
            ScalarMap::LogBounded { l, u } => {
                let s = logistic(theta);
                let p = (l + (u - l) * s).exp();
                (p, p * (u - l) * s * (1.0 - s))
            }
            ScalarMap::Bounded { lo, hi } => {
                let s = logistic(theta);
                (lo + (hi - lo) * s, (hi - lo) * s * (1.0 - s))
            }
            ScalarMap::Lower { lo } => {
                let e = theta.exp();
                (lo + e, e)
            }
            ScalarMap::Upper { hi } => {
                let e = theta.exp();
                (hi - e, -e)
            }
            ScalarMap::Free => (theta, 1.0),
        }
    }
    /// `θ` of a value `p` within the bounds; a value at a bound (the open map never reaches
    /// it) is moved [`BOUND_START_FRACTION`] of the range inside (of the unit range on a
    /// half-bounded map).
    pub(super) fn inverse(self, p: f64) -> f64 {
        let f = BOUND_START_FRACTION;
        let inside = |y: f64| y.clamp(f, 1.0 - f);
        match self {
            ScalarMap::LogBounded { l, u } => logit(inside((p.ln() - l) / (u - l))),
            ScalarMap::Bounded { lo, hi } => logit(inside((p - lo) / (hi - lo))),
            ScalarMap::Lower { lo } => (p - lo).max(f).ln(),
            ScalarMap::Upper { hi } => (hi - p).max(f).ln(),
            ScalarMap::Free => p,
        }
    }
}
