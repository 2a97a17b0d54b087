//! The uncertain state-space model of a chain: the exact symbolic second-order model
//! `M(δ) q̈ + C(δ) q̇ + K(δ) q = B(δ) u`, `y = Cq(δ) q + Cv(δ) q̇` realised as one LFT
//! `F_u(M(s), Δ)` over the whole parameter box.
//!
//! With `x = [q; q̇]`, the constant matrix `S(δ) = [[0, I, 0], [−M⁻¹K, −M⁻¹C, M⁻¹B],
//! [Cq, Cv, 0]]` (rows `[ẋ; y]`, columns `[x; u]`) is built in LFR algebra:
//! `M(δ)` and `[−K, −C, B](δ)` by the SVD-Horner realisation of polynomial matrices, `M⁻¹` by
//! the exact LFR inverse (channel inversion), then the structured reduction. An LFR
//! `S = D + C Δ (I − A Δ)⁻¹ B` becomes the interconnection with Δ channels first:
//! `z = A w + B [x; u]`, `[ẋ; y] = C w + D [x; u]`, `w = Δ z`.
//!
//! An off-centre parameter (bilinear δ map, `p = (p₀ + b δ)/(1 + c δ)`) is realised in its
//! centred coordinate `u = (c + δ)/(1 + c δ)`, in which `p` is affine and the matrices are
//! those of the same model with the range centred (the centred forms the entries carry,
//! [`Rational::in_centred_variables`]); `u(δ)` is then put into the realisation exactly,
//! channel for channel ([`Lfr::with_bilinear_channels`]), so that the Δ is the centred
//! model's and `δ = −1, 0, 1` stay the lower bound, the nominal, the upper bound.

use faer::Mat;
use skychain_runtime::StateSpace;
use skychain_runtime::uncertain::{UncertainParameter, UncertainSystem};
use thiserror::Error;

use crate::lfr::{Lfr, LfrError};
use crate::mechanics::assembly::SecondOrderModel;
use crate::symbolic::{Bilinear, Poly, Rational, realize_poly_matrix, realize_rational};

/// Rank tolerance of the final structured reduction.
const REDUCE_TOL: f64 = 1e-12;

/// Why the uncertain model could not be realised.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RealizationError {
    #[error("LFT realisation: {0}")]
    Lfr(#[from] LfrError),
    #[error("uncertain system: {0}")]
    System(#[from] skychain_runtime::LtiError),
}

/// The realised model and its occurrence counts.
#[derive(Debug, Clone)]
pub struct LftModel {
    /// `F_u(M(s), Δ)`, Δ channels grouped by parameter.
    pub system: UncertainSystem,
    /// Repetitions of each parameter in a naive realisation: every entry of `M`, `C`, `K`,
    /// `B`, `Cq`, `Cv` realised on its own (what arithmetic on uncertain scalars gives).
    pub naive_repetitions: Vec<usize>,
}

/// A matrix of rationals: its polynomial entries realised together, the others entry by entry.
pub(crate) fn realize_rational_matrix(rows: &[Vec<Rational>]) -> Result<Lfr, LfrError> {
    let (r, c) = (rows.len(), rows.first().map_or(0, Vec::len));
    let poly: Vec<Vec<Poly>> = rows
        .iter()
        .map(|row| {
            row.iter()
                .map(|e| {
                    if e.is_polynomial() {
                        let d = e
                            .den()
                            .as_constant()
                            .expect("invariant: polynomial has a constant denominator");
                        e.num().scale(1.0 / d)
                    } else {
                        Poly::zero()
                    }
                })
                .collect()
        })
        .collect();
    let mut out = realize_poly_matrix(&poly);
    for (i, row) in rows.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            if !e.is_polynomial() {
                // e at (i, j): E_i · e · E_jᵀ
                let ei = Lfr::constant(Mat::from_fn(r, 1, |k, _| f64::from(u8::from(k == i))));
                let ej = Lfr::constant(Mat::from_fn(1, c, |_, k| f64::from(u8::from(k == j))));
                out = out.add(&ei.mul(&realize_rational(e)?)?.mul(&ej)?)?;
            }
        }
    }
    Ok(out)
}

/// `[B₁ B₂ …]` of row-major blocks with `nrows` rows and the given widths (an empty block,
/// as `Cq` with no outputs, counts as zeros).
fn hcat_rows(blocks: &[&Vec<Vec<Rational>>], nrows: usize, widths: &[usize]) -> Vec<Vec<Rational>> {
    let mut rows = Vec::with_capacity(nrows);
    for i in 0..nrows {
        let mut row = Vec::new();
        for (b, &w) in blocks.iter().zip(widths) {
            for j in 0..w {
                row.push(
                    b.get(i)
                        .map_or_else(|| Rational::from(0.0), |r| r[j].clone()),
                );
            }
        }
        rows.push(row);
    }
    rows
}

/// The bilinear factors (off-centre parameters, one per δ) met in `mats`.
fn bilinear_factors<'a>(mats: impl IntoIterator<Item = &'a Vec<Vec<Rational>>>) -> Vec<Bilinear> {
    let mut out: Vec<Bilinear> = Vec::new();
    for e in mats.into_iter().flatten().flatten() {
        for f in e.bilinear_factors() {
            if !out.iter().any(|g| g.var == f.var) {
                out.push(*f);
            }
        }
    }
    out
}

/// `x` in the centred variables `u_k` of the given factors ([`Rational::in_centred_variables`]).
fn in_centred_variables(x: &[Vec<Rational>], factors: &[Bilinear]) -> Vec<Vec<Rational>> {
    x.iter()
        .map(|r| r.iter().map(|e| e.in_centred_variables(factors)).collect())
        .collect()
}

/// The coordinates the state keeps: all but the *ignorable* ones, whose position and rate
/// appear in no restoring force, no damping and no output (the free translation of a
/// floating chain). Their states drive nothing: the rows of the other states' derivatives
/// have zero columns for them, so dropping them (with their own rows) leaves every
/// input–output map exact and removes the uncontrollable-or-unobservable poles at s = 0
/// they carry.
pub fn kept_coordinates(model: &SecondOrderModel<Rational>) -> Vec<usize> {
    let n = model.coordinates.len();
    let zero_col = |x: &Vec<Vec<Rational>>, j: usize| x.iter().all(|r| r[j].is_zero());
    (0..n)
        .filter(|&j| {
            !(zero_col(&model.stiffness, j)
                && zero_col(&model.damping, j)
                && zero_col(&model.output_position, j)
                && zero_col(&model.output_rate, j))
        })
        .collect()
}

/// Realises a symbolic second-order model over the given parameters (δ order). The state is
/// `[q; q̇]` over the [`kept_coordinates`].
pub fn realize(
    model: &SecondOrderModel<Rational>,
    parameters: Vec<UncertainParameter>,
) -> Result<LftModel, RealizationError> {
    let n = model.coordinates.len();
    let m = model.inputs.len();
    let p = model.outputs.len();
    let zero = Rational::from(0.0);
    let neg = |x: &Vec<Vec<Rational>>| -> Vec<Vec<Rational>> {
        x.iter()
            .map(|r| r.iter().map(Rational::neg).collect())
            .collect()
    };

    let keep = kept_coordinates(model);
    let nk = keep.len();
    let cols = |x: &Vec<Vec<Rational>>| -> Vec<Vec<Rational>> {
        x.iter()
            .map(|r| keep.iter().map(|&j| r[j].clone()).collect())
            .collect()
    };

    let rhs = hcat_rows(
        &[
            &neg(&cols(&model.stiffness)),
            &neg(&cols(&model.damping)),
            &model.input,
        ],
        n,
        &[nk, nk, m],
    );
    let out_rows = hcat_rows(
        &[&cols(&model.output_position), &cols(&model.output_rate)],
        p,
        &[nk, nk],
    );
    let out_rows: Vec<Vec<Rational>> = out_rows
        .into_iter()
        .map(|mut r| {
            r.extend(std::iter::repeat_n(zero.clone(), m));
            r
        })
        .collect();
    // Off-centre parameters: realise in their centred variables `u_k` (their values affine,
    // the matrices those of the same model with these parameters centred), then put
    // `u_k(δ_k)` into the realisation ([`Lfr::with_bilinear_channels`], which keeps every
    // channel): the Δ size of the centred model.
    let factors = bilinear_factors([&model.mass, &rhs, &out_rows]);
    let (mass, rhs, out_rows) = if factors.is_empty() {
        (model.mass.clone(), rhs, out_rows)
    } else {
        (
            in_centred_variables(&model.mass, &factors),
            in_centred_variables(&rhs, &factors),
            in_centred_variables(&out_rows, &factors),
        )
    };

    let mass = realize_rational_matrix(&mass)?;
    // Rows of M⁻¹ [−K −C B] for the kept coordinates only.
    let select = Lfr::constant(Mat::from_fn(nk, n, |i, j| {
        f64::from(u8::from(j == keep[i]))
    }));
    let accel = select.mul(&mass.inverse()?.mul(&realize_rational_matrix(&rhs)?)?)?;
    let top = Lfr::constant(Mat::from_fn(nk, 2 * nk + m, |i, j| {
        f64::from(u8::from(j == nk + i))
    }));
    let outputs = if p == 0 {
        Lfr::constant(Mat::zeros(0, 2 * nk + m))
    } else {
        realize_rational_matrix(&out_rows)?
    };
    let s = top.vcat(&accel)?.vcat(&outputs)?.reduce(REDUCE_TOL);
    let s = if factors.is_empty() {
        s
    } else {
        let c: Vec<(usize, f64)> = factors.iter().map(|f| (f.var, f.c)).collect();
        s.with_bilinear_channels(&c)?
    };

    let naive = naive_repetitions(model, parameters.len())?;
    let kept_names: Vec<String> = keep.iter().map(|&j| model.coordinates[j].clone()).collect();
    let system = to_uncertain_system(&s, parameters, &kept_names, &model.inputs, &model.outputs)?;
    Ok(LftModel {
        system,
        naive_repetitions: naive,
    })
}

/// Repetitions of each of `nparams` parameters in a naive realisation of the model: every
/// entry of `M`, `C`, `K`, `B`, `Cq`, `Cv` realised on its own.
pub fn naive_repetitions(
    model: &SecondOrderModel<Rational>,
    nparams: usize,
) -> Result<Vec<usize>, RealizationError> {
    let mut naive = vec![0; nparams];
    for mat in [
        &model.mass,
        &model.damping,
        &model.stiffness,
        &model.input,
        &model.output_position,
        &model.output_rate,
    ] {
        for e in mat.iter().flatten() {
            for &k in realize_rational(e)?.channels() {
                if k < naive.len() {
                    naive[k] += 1;
                }
            }
        }
    }
    Ok(naive)
}

/// The realised constant LFR `s` of `[ẋ; y]` in `[x; u]` (`x = [q; q̇]` over the coordinates
/// `kept`) as the interconnection `F_u(M(s), Δ)` with the Δ channels first, named
/// `w.PARAM.k` / `z.PARAM.k`, then the inputs and outputs, states `q` then `d(q)`.
pub(crate) fn to_uncertain_system(
    s: &Lfr,
    parameters: Vec<UncertainParameter>,
    kept: &[String],
    inputs: &[String],
    outputs: &[String],
) -> Result<UncertainSystem, RealizationError> {
    let nk = kept.len();
    let (m, p) = (inputs.len(), outputs.len());
    let (a, b, c, d) = s.matrices();
    let q = s.channels().len();
    let nx = 2 * nk;
    let am = Mat::from_fn(nx, nx, |i, j| d[(i, j)]);
    let bm = Mat::from_fn(nx, q + m, |i, j| {
        if j < q { c[(i, j)] } else { d[(i, nx + j - q)] }
    });
    let cm = Mat::from_fn(q + p, nx, |i, j| {
        if i < q { b[(i, j)] } else { d[(nx + i - q, j)] }
    });
    let dm = Mat::from_fn(q + p, q + m, |i, j| match (i < q, j < q) {
        (true, true) => a[(i, j)],
        (true, false) => b[(i, nx + j - q)],
        (false, true) => c[(nx + i - q, j)],
        (false, false) => d[(nx + i - q, nx + j - q)],
    });
    let channel_names = |prefix: &str| -> Vec<String> {
        let mut count = vec![0usize; parameters.len()];
        s.channels()
            .iter()
            .map(|&k| {
                count[k] += 1;
                format!(
                    "{prefix}.{}.{}",
                    parameters.get(k).map_or("?", |p| p.name.as_str()),
                    count[k]
                )
            })
            .collect()
    };
    let states = kept
        .iter()
        .cloned()
        .chain(kept.iter().map(|c| format!("d({c})")));
    let interconnection = StateSpace::new(am, bm, cm, dm)?
        .with_inputs(channel_names("w").into_iter().chain(inputs.iter().cloned()))?
        .with_outputs(
            channel_names("z")
                .into_iter()
                .chain(outputs.iter().cloned()),
        )?
        .with_states(states)?;
    let system = UncertainSystem::new(interconnection, parameters, s.channels().to_vec())?;
    Ok(system)
}
