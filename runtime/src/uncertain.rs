//! Uncertain systems: a nominal interconnection `M(s)` closed by a structured real
//! parameter block `Δ = diag(δ₁ I_{r₁}, …, δ_k I_{r_k})`, `δ_i ∈ [−1, 1]` — the upper LFT
//! `F_u(M, Δ)` that the compiler produces for a `.chain` model.
//!
//! Partition of `M` (Zhou–Doyle–Glover, MATLAB `lft`): its FIRST `q = Σ r_i` inputs are
//! the Δ outputs `w`, its FIRST `q` outputs the Δ inputs `z`, with `w = Δ z`; the remaining
//! inputs and outputs are the external ones. Channel `j` of Δ carries parameter
//! `channels[j]`; channels of one parameter are contiguous.
//!
//! Each [`UncertainParameter`] maps its normalised `δ` to the physical value (SI units,
//! radians for angles):
//! - nominal at mid-range: affine, `p = c + h δ`;
//! - nominal off-centre: bilinear, `p = (p₀ + b δ)/(1 + c δ)`, through `(−1, lower)`,
//!   `(0, nominal)`, `(1, upper)` and monotone (the choice of MATLAB `ureal`);
//! - angles: the same maps act on `t = tan(θ/2)`, so that sin and cos are rational in δ.
//!
//! `δ = 0` is always the nominal system.

use faer::Mat;

use crate::interconnect::lft_upper;
use crate::{LtiError, StateSpace};

/// One uncertain real parameter: name, unit, nominal value and range (SI units; radians
/// for angles).
#[derive(Debug, Clone, PartialEq)]
pub struct UncertainParameter {
    /// Name as declared in the model.
    pub name: String,
    /// SI unit of the value, for display (`"kg"`, `"m"`, `"rad"`, `"kg*m^2"`…).
    pub unit: String,
    /// Nominal value (the value at δ = 0).
    pub nominal: f64,
    /// Lower bound (the value at δ = −1).
    pub lower: f64,
    /// Upper bound (the value at δ = +1).
    pub upper: f64,
    /// True for an angle realised through `t = tan(θ/2)`.
    pub angle: bool,
}

/// The coefficients `(p₀, b, c)` of `x = (p₀ + b δ)/(1 + c δ)` through `(−1, lo)`, `(0, nom)`,
/// `(1, hi)`; `c = 0` when the nominal is mid-range (then the map is affine).
pub fn normalisation_coefficients(nominal: f64, lower: f64, upper: f64) -> (f64, f64, f64) {
    let c = (2.0 * nominal - upper - lower) / (upper - lower);
    if c.abs() <= 1e-14 {
        return (nominal, (upper - lower) / 2.0, 0.0);
    }
    (nominal, upper * (1.0 + c) - nominal, c)
}

impl UncertainParameter {
    /// Checks the range: `lower < nominal < upper`, all finite, and inside (−π, π) for an
    /// angle.
    pub fn validate(&self) -> Result<(), LtiError> {
        let (n, lo, hi) = (self.nominal, self.lower, self.upper);
        if !(lo.is_finite() && hi.is_finite() && lo < n && n < hi) {
            return Err(LtiError::InvalidArgument(format!(
                "parameter `{}`: nominal {n} must lie strictly inside [{lo}, {hi}]",
                self.name
            )));
        }
        if self.angle && (lo <= -std::f64::consts::PI || hi >= std::f64::consts::PI) {
            return Err(LtiError::InvalidArgument(format!(
                "angle parameter `{}`: range [{lo}, {hi}] rad reaches ±π where tan(θ/2) is infinite",
                self.name
            )));
        }
        Ok(())
    }

    /// `(nominal, lower, upper)` of the mapped quantity: the value, or `tan(θ/2)`.
    pub fn mapped_range(&self) -> (f64, f64, f64) {
        if self.angle {
            let t = |x: f64| (x / 2.0).tan();
            (t(self.nominal), t(self.lower), t(self.upper))
        } else {
            (self.nominal, self.lower, self.upper)
        }
    }

    /// The physical value at a normalised `δ ∈ [−1, 1]`.
    pub fn to_physical(&self, delta: f64) -> f64 {
        let (nom, lo, hi) = self.mapped_range();
        let (p0, b, c) = normalisation_coefficients(nom, lo, hi);
        let x = (p0 + b * delta) / (1.0 + c * delta);
        if self.angle { 2.0 * x.atan() } else { x }
    }

    /// The normalised `δ` of a physical value (inverse of [`Self::to_physical`]).
    pub fn to_delta(&self, physical: f64) -> f64 {
        let (nom, lo, hi) = self.mapped_range();
        let (p0, b, c) = normalisation_coefficients(nom, lo, hi);
        let x = if self.angle {
            (physical / 2.0).tan()
        } else {
            physical
        };
        // x (1 + cδ) = p₀ + bδ  ⇒  δ = (x − p₀)/(b − c x)
        (x - p0) / (b - c * x)
    }
}

/// An uncertain system `F_u(M, Δ(δ))` (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct UncertainSystem {
    m: StateSpace,
    parameters: Vec<UncertainParameter>,
    channels: Vec<usize>,
}

impl UncertainSystem {
    /// Builds an uncertain system. `channels[j]` is the parameter of Δ channel `j`;
    /// channels of one parameter must be contiguous; `M` needs at least `q` inputs and
    /// outputs.
    pub fn new(
        m: StateSpace,
        parameters: Vec<UncertainParameter>,
        channels: Vec<usize>,
    ) -> Result<Self, LtiError> {
        let q = channels.len();
        if q > m.ninputs() || q > m.noutputs() {
            return Err(LtiError::DimensionMismatch {
                context: "uncertain system: Δ channels of M".into(),
                expected: format!("at least {q} inputs and outputs"),
                found: format!("{} inputs, {} outputs", m.ninputs(), m.noutputs()),
            });
        }
        for p in &parameters {
            p.validate()?;
        }
        if let Some(&k) = channels.iter().find(|&&k| k >= parameters.len()) {
            return Err(LtiError::InvalidArgument(format!(
                "Δ channel refers to parameter {k}, but there are {} parameters",
                parameters.len()
            )));
        }
        for (j, w) in channels.windows(2).enumerate() {
            if w[0] != w[1] && channels[..=j].contains(&w[1]) {
                return Err(LtiError::InvalidArgument(format!(
                    "Δ channels of parameter `{}` are not contiguous",
                    parameters[w[1]].name
                )));
            }
        }
        Ok(Self {
            m,
            parameters,
            channels,
        })
    }

    /// The interconnection `M(s)` (Δ channels first).
    pub fn interconnection(&self) -> &StateSpace {
        &self.m
    }

    /// The uncertain parameters, in δ order.
    pub fn parameters(&self) -> &[UncertainParameter] {
        &self.parameters
    }

    /// Parameter index of each Δ channel.
    pub fn channels(&self) -> &[usize] {
        &self.channels
    }

    /// Number of Δ channels `q`.
    pub fn nchannels(&self) -> usize {
        self.channels.len()
    }

    /// Repetitions `r_i` of each parameter in Δ, in parameter order.
    pub fn repetitions(&self) -> Vec<usize> {
        let mut r = vec![0; self.parameters.len()];
        for &k in &self.channels {
            r[k] += 1;
        }
        r
    }

    /// `Δ(δ) = diag(δ_{channels[j]})`.
    pub fn delta_block(&self, delta: &[f64]) -> Result<Mat<f64>, LtiError> {
        if delta.len() != self.parameters.len() {
            return Err(LtiError::DimensionMismatch {
                context: "normalised parameter vector δ".into(),
                expected: format!("{} values", self.parameters.len()),
                found: format!("{}", delta.len()),
            });
        }
        if let Some((k, d)) = delta.iter().enumerate().find(|(_, d)| !d.is_finite()) {
            return Err(LtiError::InvalidArgument(format!(
                "δ of `{}` is {d}",
                self.parameters[k].name
            )));
        }
        let q = self.channels.len();
        Ok(Mat::from_fn(q, q, |i, j| {
            if i == j { delta[self.channels[i]] } else { 0.0 }
        }))
    }

    /// The system at a normalised parameter point, `F_u(M, Δ(δ))`. Fails with
    /// [`LtiError::IllPosed`] where `I − M₁₁(∞) Δ` is singular.
    pub fn at_delta(&self, delta: &[f64]) -> Result<StateSpace, LtiError> {
        let d = self.delta_block(delta)?;
        lft_upper(&self.m, &d)
    }

    /// The system at physical parameter values (SI units, radians for angles).
    pub fn at_physical(&self, values: &[f64]) -> Result<StateSpace, LtiError> {
        if values.len() != self.parameters.len() {
            return Err(LtiError::DimensionMismatch {
                context: "physical parameter values".into(),
                expected: format!("{} values", self.parameters.len()),
                found: format!("{}", values.len()),
            });
        }
        let delta: Vec<f64> = self
            .parameters
            .iter()
            .zip(values)
            .map(|(p, &v)| p.to_delta(v))
            .collect();
        self.at_delta(&delta)
    }

    /// The nominal system (δ = 0).
    pub fn nominal(&self) -> Result<StateSpace, LtiError> {
        self.at_delta(&vec![0.0; self.parameters.len()])
    }

    /// The same uncertain system over the sub-box `lo ≤ δ ≤ hi` of its normalised box
    /// (`−1 ≤ lo_i < hi_i ≤ 1`), renormalised: `δ = c + r δ'` with `c = (lo + hi)/2`,
    /// `r = (hi − lo)/2` and `δ' ∈ [−1, 1]`.
    ///
    /// With `Δ = Δ_c + R^{1/2} Δ' R^{1/2}` (`Δ_c = Δ(c)`, `R = Δ(r)`), the new interconnection
    /// is `F_u(M_aug, Δ_c)`: `M_aug` has `M`'s Δ inputs fed `w_c + R^{1/2} w'` and a copy
    /// `z' = R^{1/2} z` of its Δ outputs, so `F_u(M', Δ(δ')) = F_u(M, Δ(c + r δ'))` exactly
    /// (same states, same channel layout). Each parameter's new range is the image of its
    /// sub-interval: a bilinear map composed with an affine one is bilinear and is fixed by
    /// three points, so [`UncertainParameter::to_physical`] of the new parameter at `δ'`
    /// equals the old one at `c + r δ'`. Fails with [`LtiError::IllPosed`] when
    /// `I − M₁₁(∞) Δ_c` is singular.
    pub fn restricted(&self, lo: &[f64], hi: &[f64]) -> Result<Self, LtiError> {
        let k = self.parameters.len();
        if lo.len() != k || hi.len() != k {
            return Err(LtiError::DimensionMismatch {
                context: "sub-box bounds".into(),
                expected: format!("{k} lower and upper values"),
                found: format!("{} and {}", lo.len(), hi.len()),
            });
        }
        if let Some(i) = (0..k).find(|&i| !(-1.0 <= lo[i] && lo[i] < hi[i] && hi[i] <= 1.0)) {
            return Err(LtiError::InvalidArgument(format!(
                "sub-box of `{}`: need −1 ≤ lo < hi ≤ 1, got [{}, {}]",
                self.parameters[i].name, lo[i], hi[i]
            )));
        }
        let centre: Vec<f64> = (0..k).map(|i| 0.5 * (lo[i] + hi[i])).collect();
        let root: Vec<f64> = (0..k).map(|i| (0.5 * (hi[i] - lo[i])).sqrt()).collect();
        let q = self.channels.len();
        let (m, (nu, ny)) = (&self.m, (self.m.ninputs(), self.m.noutputs()));
        // [z; R^{1/2} z; e] from [z; e] (`n` channels, the first `q` of them Δ's); its
        // transpose maps the inputs [w_c; w'; d] to [w_c + R^{1/2} w'; d].
        let copy = |n: usize| {
            Mat::from_fn(n + q, n, |i, j| match i {
                _ if i < q => f64::from(u8::from(i == j)),
                _ if i < 2 * q => {
                    if j == i - q {
                        root[self.channels[j]]
                    } else {
                        0.0
                    }
                }
                _ => f64::from(u8::from(i - q == j)),
            })
        };
        let (tin, tout) = (copy(nu).transpose().to_owned(), copy(ny));
        let rename = |names: &[String], tag: &str| -> Vec<String> {
            let mut out: Vec<String> = names[..q].to_vec();
            out.extend(names[..q].iter().map(|n| format!("{n}{tag}")));
            out.extend(names[q..].iter().cloned());
            out
        };
        let aug = StateSpace::new(
            m.a().to_owned(),
            m.b() * &tin,
            &tout * m.c(),
            &tout * m.d() * &tin,
        )?
        .with_inputs(rename(m.inputs(), "'"))?
        .with_outputs(rename(m.outputs(), "'"))?
        .with_states(m.states().iter().cloned())?;
        let dc = self.delta_block(&centre)?;
        let m2 = lft_upper(&aug, &dc)?;
        let parameters = self
            .parameters
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (lower, nominal, upper) = (
                    p.to_physical(lo[i]),
                    p.to_physical(centre[i]),
                    p.to_physical(hi[i]),
                );
                UncertainParameter {
                    lower,
                    nominal,
                    upper,
                    ..p.clone()
                }
            })
            .collect();
        Self::new(m2, parameters, self.channels.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(name: &str, nominal: f64, lower: f64, upper: f64, angle: bool) -> UncertainParameter {
        UncertainParameter {
            name: name.into(),
            unit: String::new(),
            nominal,
            lower,
            upper,
            angle,
        }
    }

    #[test]
    fn parameter_maps_hit_nominal_and_bounds() {
        for p in [
            param("m", 1500.0, 1425.0, 1575.0, false),
            param("ballast", 250.0, 0.0, 1000.0, false),
            param("el", 0.2, 5f64.to_radians(), 20f64.to_radians(), true),
        ] {
            for (d, v) in [(-1.0, p.lower), (0.0, p.nominal), (1.0, p.upper)] {
                assert!(
                    (p.to_physical(d) - v).abs() <= 1e-12 * v.abs().max(1.0),
                    "{} at {d}",
                    p.name
                );
                assert!((p.to_delta(v) - d).abs() < 1e-12, "{} at {v}", p.name);
            }
        }
        assert!(param("x", 3.0, 1.0, 2.0, false).validate().is_err());
        assert!(param("a", 0.0, -3.2, 1.0, true).validate().is_err());
    }

    #[test]
    fn mass_spring_with_uncertain_stiffness() {
        // ẍ = −k x + u, k = 2 ± 50 %: k = 2 + δ, so M has one Δ channel with z = x, w = −δ z.
        // States (x, v); inputs (w, u); outputs (z, y = x).
        let m = StateSpace::new(
            Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-2.0, 0.0]][i][j]),
            Mat::from_fn(2, 2, |i, j| [[0.0, 0.0], [-1.0, 1.0]][i][j]),
            Mat::from_fn(2, 2, |i, j| [[1.0, 0.0], [1.0, 0.0]][i][j]),
            Mat::zeros(2, 2),
        )
        .unwrap();
        let sys = UncertainSystem::new(m, vec![param("k", 2.0, 1.0, 3.0, false)], vec![0]).unwrap();
        assert_eq!(sys.repetitions(), vec![1]);
        for k in [1.0, 2.0, 2.5, 3.0] {
            let g = sys.at_physical(&[k]).unwrap();
            assert_eq!((g.ninputs(), g.noutputs()), (1, 1));
            let s = faer::c64::new(0.0, 0.7);
            let v = g.eval(s).unwrap()[(0, 0)];
            let expect = faer::c64::new(1.0, 0.0) / (s * s + faer::c64::new(k, 0.0));
            assert!((v - expect).norm() < 1e-12 * expect.norm(), "k = {k}");
        }
        assert!(sys.at_delta(&[0.0, 1.0]).is_err());
    }

    #[test]
    fn a_restricted_system_is_the_original_on_the_sub_box() {
        // A 3-state M with parameters of 2 and 1 Δ channels, 1 external input and output.
        let (n, q) = (3, 3);
        let v =
            |i: usize, j: usize, seed: usize| ((i * 7 + j * 13 + seed) % 11) as f64 / 11.0 - 0.45;
        let a = Mat::from_fn(n, n, |i, j| v(i, j, 1) - if i == j { 2.0 } else { 0.0 });
        let m = StateSpace::new(
            a,
            Mat::from_fn(n, q + 1, |i, j| v(i, j, 2)),
            Mat::from_fn(q + 1, n, |i, j| v(i, j, 3)),
            Mat::from_fn(q + 1, q + 1, |i, j| 0.3 * v(i, j, 4)),
        )
        .unwrap();
        let params = vec![
            param("ballast", 250.0, 0.0, 1000.0, false),
            param("el", 0.2, 5f64.to_radians(), 20f64.to_radians(), true),
        ];
        let sys = UncertainSystem::new(m, params, vec![0, 0, 1]).unwrap();
        let (lo, hi) = ([-0.5, 0.25], [0.1, 1.0]);
        let sub = sys.restricted(&lo, &hi).unwrap();
        assert_eq!(sub.interconnection().nstates(), n);
        let s = faer::c64::new(0.0, 0.9);
        for d in [[-1.0, -1.0], [0.0, 0.0], [0.3, -0.7], [1.0, 1.0]] {
            let full: Vec<f64> = (0..2)
                .map(|i| 0.5 * (lo[i] + hi[i]) + 0.5 * (hi[i] - lo[i]) * d[i])
                .collect();
            let g1 = sub.at_delta(&d).unwrap().eval(s).unwrap()[(0, 0)];
            let g0 = sys.at_delta(&full).unwrap().eval(s).unwrap()[(0, 0)];
            assert!(
                (g1 - g0).norm() <= 1e-12 * g0.norm().max(1.0),
                "{d:?}: {g1} vs {g0}"
            );
            for i in 0..2 {
                let (p1, p0) = (
                    sub.parameters()[i].to_physical(d[i]),
                    sys.parameters()[i].to_physical(full[i]),
                );
                assert!((p1 - p0).abs() <= 1e-12 * p0.abs().max(1.0), "{i} at {d:?}");
            }
        }
        assert!(sys.restricted(&[0.2, 0.0], &[0.1, 1.0]).is_err());
        assert!(sys.restricted(&[-1.5, 0.0], &[0.1, 1.0]).is_err());
    }
}
