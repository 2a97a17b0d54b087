//! Input sources of the streaming simulator: values of some input channels at each step.
//!
//! This module owns the [`InputSource`] trait and the sources [`WhiteNoise`] (seeded,
//! each channel at its own rate with sample-and-hold), [`Step`], [`Reference`] (any
//! function of time) and [`Recorded`] (samples given as arrays, e.g. parsed from a CSV
//! by the CLI). Time is in seconds; step `k` is at `t = k T`, `T` the simulator's period.
//!
//! **Noise variance convention.** A [`NoiseChannel`] at rate `f` Hz draws an independent
//! `N(0, σ²)` value at `t = j / f` and holds it for `h = 1/f` s. Such a held sequence has
//! the two-sided PSD `Φ(ω) = σ² h sinc²(ωh/2)` (rad/s, `sinc x = sin x / x`), equal to
//! `σ² h` well inside its band `|ω| ≪ π f`. To stand for a white noise of two-sided
//! intensity `W` (the convention of [`super::discretize`]), `σ² = W f`
//! ([`NoiseChannel::from_intensity`]); for a one-sided density `S₁ = 2W` in units²/Hz
//! (a sensor datasheet's noise density `ρ = √S₁` in units/√Hz), `σ = ρ √(f/2)`
//! ([`NoiseChannel::from_density`]). When `f` does not divide the simulator rate (30 Hz
//! at 200 Hz) a new value is drawn at the first step at or after `j / f`, so holds last
//! 6 or 7 steps and average exactly `1/f`.
//!
//! Each noise channel draws from its own ChaCha8 stream (seed, stream = channel index):
//! the same seed gives the same samples, whatever the other channels' rates.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::LtiError;

/// A source of values for some input channels.
pub trait InputSource {
    /// The number of channels this source writes.
    fn channels(&self) -> usize;
    /// Writes the channels' values at step `k` (time `t = k T`) into `out`
    /// (`out.len() == self.channels()`). Called once per step, with `k = 0, 1, 2, …`.
    fn fill(&mut self, k: u64, t: f64, out: &mut [f64]);
}

/// One channel of a [`WhiteNoise`] source: standard deviation of each held value and
/// sampling rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseChannel {
    /// Standard deviation `σ` of each held sample (units of the input).
    pub std: f64,
    /// Sampling rate `f` (Hz); each sample is held for `1/f` s.
    pub rate_hz: f64,
}

impl NoiseChannel {
    /// A channel whose held samples have standard deviation `std`.
    pub fn from_std(std: f64, rate_hz: f64) -> Self {
        Self { std, rate_hz }
    }
    /// A channel standing for a white noise of two-sided intensity `w` (units²·s, i.e.
    /// PSD per rad/s on `ω ∈ ℝ`): `σ² = w f`.
    pub fn from_intensity(w: f64, rate_hz: f64) -> Self {
        Self {
            std: (w * rate_hz).sqrt(),
            rate_hz,
        }
    }
    /// A channel of one-sided noise density `rho` (units/√Hz): `σ = ρ √(f/2)`.
    pub fn from_density(rho: f64, rate_hz: f64) -> Self {
        Self {
            std: rho * (0.5 * rate_hz).sqrt(),
            rate_hz,
        }
    }
}

struct ChannelState {
    spec: NoiseChannel,
    rng: ChaCha8Rng,
    /// Index `j` of the sample being held (`u64::MAX` before the first).
    held_index: u64,
    value: f64,
    /// Second Box–Muller variate, if any.
    spare: Option<f64>,
}

impl ChannelState {
    fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // Box–Muller: u1 ∈ (0, 1] so that ln u1 is finite.
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// Seeded Gaussian white noise, each channel sampled at its own rate and held (see the
/// module's variance convention).
pub struct WhiteNoise {
    channels: Vec<ChannelState>,
}

impl WhiteNoise {
    /// A source of `channels.len()` independent channels. Rates must be positive and
    /// finite, deviations finite and non-negative.
    pub fn new(seed: u64, channels: &[NoiseChannel]) -> Result<Self, LtiError> {
        let mut out = Vec::with_capacity(channels.len());
        for (i, &spec) in channels.iter().enumerate() {
            if !(spec.rate_hz.is_finite() && spec.rate_hz > 0.0) {
                return Err(LtiError::InvalidArgument(format!(
                    "noise channel {i}: rate must be positive, got {} Hz",
                    spec.rate_hz
                )));
            }
            if !(spec.std.is_finite() && spec.std >= 0.0) {
                return Err(LtiError::InvalidArgument(format!(
                    "noise channel {i}: standard deviation must be ≥ 0, got {}",
                    spec.std
                )));
            }
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            out.push(ChannelState {
                spec,
                rng,
                held_index: u64::MAX,
                value: 0.0,
                spare: None,
            });
        }
        Ok(Self { channels: out })
    }

    /// Unit-variance channels at every step of a simulator of rate `rate_hz` (the noise
    /// channels of [`super::discretize::zoh_with_white_noise`]).
    pub fn unit(seed: u64, count: usize, rate_hz: f64) -> Result<Self, LtiError> {
        Self::new(seed, &vec![NoiseChannel::from_std(1.0, rate_hz); count])
    }
}

impl InputSource for WhiteNoise {
    fn channels(&self) -> usize {
        self.channels.len()
    }
    fn fill(&mut self, _k: u64, t: f64, out: &mut [f64]) {
        for (ch, o) in self.channels.iter_mut().zip(out.iter_mut()) {
            // Sample index j = ⌊t f⌋ (with a tolerance for t = k T rounding below j/f).
            let j = (t * ch.spec.rate_hz * (1.0 + 1e-12) + 1e-9).floor() as u64;
            if j != ch.held_index {
                ch.held_index = j;
                ch.value = ch.spec.std * ch.standard_normal();
            }
            *o = ch.value;
        }
    }
}

/// A step on each channel: `amplitude[i]` for `t ≥ t0`, 0 before.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Amplitude per channel.
    pub amplitude: Vec<f64>,
    /// Step time (s).
    pub t0: f64,
}

impl InputSource for Step {
    fn channels(&self) -> usize {
        self.amplitude.len()
    }
    fn fill(&mut self, _k: u64, t: f64, out: &mut [f64]) {
        let on = t >= self.t0 - 1e-12 * self.t0.abs().max(1.0);
        for (o, &a) in out.iter_mut().zip(&self.amplitude) {
            *o = if on { a } else { 0.0 };
        }
    }
}

/// A reference signal given by a function of time: `f(t, out)` writes the channels.
pub struct Reference<F: FnMut(f64, &mut [f64])> {
    channels: usize,
    f: F,
}

impl<F: FnMut(f64, &mut [f64])> Reference<F> {
    /// A reference of `channels` channels.
    pub fn new(channels: usize, f: F) -> Self {
        Self { channels, f }
    }
}

impl<F: FnMut(f64, &mut [f64])> InputSource for Reference<F> {
    fn channels(&self) -> usize {
        self.channels
    }
    fn fill(&mut self, _k: u64, t: f64, out: &mut [f64]) {
        (self.f)(t, out)
    }
}

/// How a [`Recorded`] input is read between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// The last sample at or before `t` (zero-order hold).
    Hold,
    /// Linear between the two samples around `t`.
    Linear,
}

/// A recorded input: samples `values[k]` (one value per channel) at increasing times
/// `times[k]` (s). Before the first sample the first value is used, after the last the
/// last value. A sample counts as reached at `t ≥ times[k] − 1e-12 max(|times[k]|, 1)`
/// (the tolerance of [`Step`]), so a sample on the simulator's grid is read at its step
/// even when `k T` rounds just below it.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    times: Vec<f64>,
    values: Vec<Vec<f64>>,
    channels: usize,
    mode: Interpolation,
    cursor: usize,
}

impl Recorded {
    /// Checks that the times are finite and strictly increasing and that every sample
    /// has the same number of channels.
    pub fn new(
        times: Vec<f64>,
        values: Vec<Vec<f64>>,
        mode: Interpolation,
    ) -> Result<Self, LtiError> {
        if times.is_empty() || times.len() != values.len() {
            return Err(LtiError::InvalidArgument(format!(
                "recorded input: {} times for {} samples (need the same, at least one)",
                times.len(),
                values.len()
            )));
        }
        let channels = values[0].len();
        for (k, v) in values.iter().enumerate() {
            if v.len() != channels {
                return Err(LtiError::InvalidArgument(format!(
                    "recorded input: sample {k} has {} channels, expected {channels}",
                    v.len()
                )));
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(LtiError::NonFinite {
                    context: format!("recorded input sample {k}"),
                });
            }
        }
        if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(LtiError::InvalidArgument(
                "recorded input: times must be finite and strictly increasing".into(),
            ));
        }
        Ok(Self {
            times,
            values,
            channels,
            mode,
            cursor: 0,
        })
    }
}

impl InputSource for Recorded {
    fn channels(&self) -> usize {
        self.channels
    }
    fn fill(&mut self, _k: u64, t: f64, out: &mut [f64]) {
        let n = self.times.len();
        let reached = |tk: f64| t >= tk - 1e-12 * tk.abs().max(1.0);
        if !reached(self.times[self.cursor]) {
            self.cursor = 0; // time went back (a new run): restart the search.
        }
        while self.cursor + 1 < n && reached(self.times[self.cursor + 1]) {
            self.cursor += 1;
        }
        let i = self.cursor;
        let a = &self.values[i];
        if self.mode == Interpolation::Hold || i + 1 == n || t <= self.times[i] {
            out.copy_from_slice(a);
            return;
        }
        let b = &self.values[i + 1];
        let s = ((t - self.times[i]) / (self.times[i + 1] - self.times[i])).min(1.0);
        for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
            *o = x + s * (y - x);
        }
    }
}
