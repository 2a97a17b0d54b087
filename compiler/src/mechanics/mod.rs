//! The linearised multibody mechanics of a flight chain: a tree of rigid bodies and
//! bi-filar suspensions joined by revolute joints, linearised about its static, vertical,
//! parameter-dependent equilibrium into `M q̈ + C q̇ + K q = B u`, `y = Cq q + Cv q̇`.
//!
//! Conventions (all of [`chain`] and [`assembly`]):
//! - Frame R0: inertial, z up; every vector is projected in R0 at equilibrium; positions are
//!   absolute (m) in R0 at equilibrium. Angles are small rotation vectors (rad); the
//!   rotation of a body is the sum of the rotations along its path from the root.
//! - Generalised coordinates `q`: the root's translation of its reference point (the R0
//!   origin, fixed to the root body) and its rotation (x, y, z), then for each joint one
//!   relative rotation per axis (child relative to parent, about the R0 axis at
//!   equilibrium), and for each bi-filar its twist ψ (its lower port relative to its body,
//!   about z). A bi-filar body yaws with its upper port.
//! - Mass matrix from the kinetic energy `Σ ½ m |v_G|² + ½ ωᵀ J_G ω` (+ the translational
//!   added mass at the buoyancy centre); stiffness from the Hessian of the potential
//!   `Σ m g z_G − B z_CB + ½ Σ k ψ²` at the equilibrium. At an equilibrium the Hessian does
//!   not depend on how rotations are parametrised, and it equals the "parameter-dependent
//!   trim" terms `[F₀]ˣ[PC]ˣ` of the two-port block models summed over the chain
//!   (`shared/models/flight-chain-equations.md`, §3.2–3.4).
//! - Damping: absolute rotational damping of a body (`J_θᵀ Γ J_θ`), relative viscous damping
//!   on joint coordinates and on twists.
//! - Inputs: a force at a point (`J_r(X)ᵀ F`), a torque on a body (`J_θᵀ T`), a torque across
//!   a joint (+ on the child, − on the parent: the joint coordinate's generalised force).
//!
//! Everything is generic over a [`Scalar`]: `f64` gives the plain numeric model at given
//! physical values (no LFT involved), and [`crate::symbolic::Rational`] gives the exact
//! symbolic matrices in δ that [`crate::symbolic`] realises as one LFT.

pub mod assembly;
pub mod chain;
pub mod modes;

use crate::symbolic::Rational;

/// The field the mechanics is computed in: plain numbers or exact rational functions of δ.
pub trait Scalar: Clone + std::fmt::Debug + PartialEq {
    /// A constant.
    fn constant(x: f64) -> Self;
    /// `self + other`.
    fn plus(&self, other: &Self) -> Self;
    /// `self − other`.
    fn minus(&self, other: &Self) -> Self;
    /// `self · other`.
    fn times(&self, other: &Self) -> Self;
    /// `α · self`.
    fn scaled(&self, alpha: f64) -> Self;
    /// True when exactly zero (used to skip work, never for decisions of physics).
    fn is_exact_zero(&self) -> bool;
    /// `1 / self`, `None` for zero.
    fn reciprocal(&self) -> Option<Self>;
}

impl Scalar for f64 {
    fn constant(x: f64) -> Self {
        x
    }
    fn plus(&self, other: &Self) -> Self {
        self + other
    }
    fn minus(&self, other: &Self) -> Self {
        self - other
    }
    fn times(&self, other: &Self) -> Self {
        self * other
    }
    fn scaled(&self, alpha: f64) -> Self {
        self * alpha
    }
    fn is_exact_zero(&self) -> bool {
        *self == 0.0
    }
    fn reciprocal(&self) -> Option<Self> {
        (*self != 0.0).then(|| 1.0 / self)
    }
}

impl Scalar for Rational {
    fn constant(x: f64) -> Self {
        Rational::from(x)
    }
    fn plus(&self, other: &Self) -> Self {
        self.add(other)
    }
    fn minus(&self, other: &Self) -> Self {
        self.sub(other)
    }
    fn times(&self, other: &Self) -> Self {
        if self.is_zero() || other.is_zero() {
            return Rational::from(0.0);
        }
        self.mul(other)
    }
    fn scaled(&self, alpha: f64) -> Self {
        self.scale(alpha)
    }
    fn is_exact_zero(&self) -> bool {
        self.is_zero()
    }
    fn reciprocal(&self) -> Option<Self> {
        self.inv().ok()
    }
}

/// A 3-vector of scalars.
pub type Vec3<S> = [S; 3];

/// `a − b`.
pub fn sub3<S: Scalar>(a: &Vec3<S>, b: &Vec3<S>) -> Vec3<S> {
    [a[0].minus(&b[0]), a[1].minus(&b[1]), a[2].minus(&b[2])]
}

/// `a × b`.
pub fn cross<S: Scalar>(a: &Vec3<S>, b: &Vec3<S>) -> Vec3<S> {
    [
        a[1].times(&b[2]).minus(&a[2].times(&b[1])),
        a[2].times(&b[0]).minus(&a[0].times(&b[2])),
        a[0].times(&b[1]).minus(&a[1].times(&b[0])),
    ]
}

/// `a · b`.
pub fn dot<S: Scalar>(a: &Vec3<S>, b: &Vec3<S>) -> S {
    a[0].times(&b[0])
        .plus(&a[1].times(&b[1]))
        .plus(&a[2].times(&b[2]))
}

/// The constant vector `(x, y, z)`.
pub fn vec3<S: Scalar>(x: f64, y: f64, z: f64) -> Vec3<S> {
    [S::constant(x), S::constant(y), S::constant(z)]
}
