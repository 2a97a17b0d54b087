//! The branch and bound over the parameter box (`--split`): tighter worst-case-gain bounds,
//! the margin certificate across a lightly damped resonance, a certified declared box or a
//! closer destabilising point, the spectral-abscissa ascent into a flutter tongue, and the
//! gaps of a system with a fast pole.

use faer::Mat;
use skychain_runtime::StateSpace;
use skychain_runtime::robust::{RobstabOptions, WcGainOptions, robust_stability, worst_case_gain};
use skychain_runtime::uncertain::UncertainSystem;

use super::{Lcg, param, random_system};

/// Box splitting (branch and bound) tightens a conservative certified bound: on the first
/// random system whose whole-box D,G bound exceeds the attained gain by over 3 %, a
/// partition into at most 8 sub-boxes brings the gap under 1 %, the sub-boxes tile the box
/// and every sub-box bound is at least the gain attained inside it.
#[test]
fn splitting_the_box_tightens_a_conservative_bound() {
    use skychain_runtime::robust::SplitOptions;
    let mut rng = Lcg(2024);
    let (sys, wc) = (0..400)
        .find_map(|_| {
            let sys = random_system(&mut rng);
            let nominal = sys.nominal().unwrap();
            if skychain_runtime::analysis::spectral_abscissa(&nominal).unwrap() >= -1e-3 {
                return None;
            }
            let wc = worst_case_gain(&sys, &WcGainOptions::default()).unwrap();
            (wc.lower.is_finite() && wc.upper > 1.03 * wc.lower).then_some((sys, wc))
        })
        .expect("a random system with a conservative bound");
    let opts = WcGainOptions {
        split: SplitOptions {
            max_boxes: 8,
            tolerance: 0.005,
        },
        ..Default::default()
    };
    let ws = worst_case_gain(&sys, &opts).unwrap();
    let split = ws.split.as_ref().expect("the box was split");
    assert_eq!(ws.lower, wc.lower);
    assert!(
        ws.upper >= ws.lower && ws.upper < 1.01 * ws.lower && ws.upper < wc.upper,
        "{} → [{}, {}]",
        wc.upper,
        ws.lower,
        ws.upper
    );
    assert!(!split.bands.is_empty());
    let k = sys.parameters().len();
    for band in &split.bands {
        assert!(band.boxes.len() >= 2 && band.boxes.len() <= 8);
        assert!(band.lo < band.hi);
        // A tiling: volumes add up to the box's, and sampled points fall in exactly one box
        // (boundaries aside).
        let volume: f64 = band
            .boxes
            .iter()
            .map(|b| (0..k).map(|i| b.hi[i] - b.lo[i]).product::<f64>())
            .sum();
        assert!(
            (volume - 2f64.powi(k as i32)).abs() < 1e-12,
            "volume {volume}"
        );
        // Over the band, each sub-box's level bounds the gain of its points.
        let top = if band.hi.is_finite() {
            band.hi
        } else {
            1e4 * band.lo.max(1.0)
        };
        let omegas: Vec<f64> = (0..=40)
            .map(|i| band.lo.max(1e-6) * (top / band.lo.max(1e-6)).powf(f64::from(i) / 40.0))
            .collect();
        for j in 0..50 {
            let d = skychain_runtime::robust::sample_delta(k, 7, j);
            let inside: Vec<_> = band
                .boxes
                .iter()
                .filter(|b| (0..k).all(|i| b.lo[i] <= d[i] && d[i] <= b.hi[i]))
                .collect();
            assert_eq!(inside.len(), 1, "{d:?}");
            let s = skychain_runtime::freqresp::sigma(&sys.at_delta(&d).unwrap(), &omegas).unwrap();
            let g = s.iter().map(|v| v[0]).fold(0.0_f64, f64::max);
            assert!(
                g <= inside[0].level(),
                "{d:?}: {} > {}",
                g,
                inside[0].level()
            );
        }
    }
    // And the whole bound holds everywhere.
    assert_bounds_sampled_gains(&sys, ws.upper);
    // A zero tolerance and a budget of one split leave a half over the goal (the lower
    // bound itself: a certified level exceeds it by the margin at least): its sweep gave
    // up at the goal while splitting, and is then certified to its own, finite, level.
    let one = WcGainOptions {
        split: SplitOptions {
            max_boxes: 2,
            tolerance: 0.0,
        },
        ..Default::default()
    };
    let w2 = worst_case_gain(&sys, &one).unwrap();
    let split = w2.split.as_ref().expect("the box was split");
    let goal = w2.lower;
    let levels: Vec<f64> = split
        .bands
        .iter()
        .flat_map(|b| b.boxes.iter().map(|x| x.level()))
        .collect();
    assert!(
        levels.iter().all(|l| l.is_finite()) && levels.iter().any(|&l| l > goal),
        "{levels:?} (goal {goal})"
    );
    assert!(
        w2.upper.is_finite() && w2.upper >= ws.upper && w2.upper >= w2.lower,
        "[{}, {}] vs {}",
        w2.lower,
        w2.upper,
        ws.upper
    );
    assert_bounds_sampled_gains(&sys, w2.upper);
}

/// `upper` is at least the H∞ norm of `sys` at 50 seeded points of its box.
fn assert_bounds_sampled_gains(sys: &UncertainSystem, upper: f64) {
    let k = sys.parameters().len();
    for j in 0..50 {
        let d = skychain_runtime::robust::sample_delta(k, 7, j);
        let g = skychain_runtime::norms::hinf_norm(&sys.at_delta(&d).unwrap()).unwrap();
        assert!(g.value <= upper, "{d:?}: {} > {}", g.value, upper);
    }
}

/// Two lightly damped modes (ζ = 0.005 near 1 rad/s) and four non-symmetric stiffness
/// perturbations `−a f_i (g_iᵀ (x, v))`, each its own parameter on [−1, 1]: the `t`-th
/// draw of a seeded generator.
fn lightly_damped_system(t: usize) -> UncertainSystem {
    let mut rng = Lcg(11);
    let (n, c, amp) = (2, 0.01, 0.2);
    let mut draw = || {
        let k0 = [1.0, 1.0 + 0.05 * rng.next()];
        let dirs: Vec<(Vec<f64>, Vec<f64>)> = (0..4)
            .map(|_| {
                let f: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let mut g: Vec<f64> = f.iter().map(|x| x + 0.3 * rng.next()).collect();
                g.extend((0..n).map(|_| 0.02 * rng.next()));
                (f, g)
            })
            .collect();
        (k0, dirs)
    };
    let (k0, dirs) = (0..=t).map(|_| draw()).last().expect("a draw");
    let q = dirs.len();
    let a = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, false) if j == n + i => 1.0,
        (false, true) if j == i - n => -k0[j],
        (false, false) if j == i => -c,
        _ => 0.0,
    });
    let b = Mat::from_fn(
        2 * n,
        q,
        |i, j| if i >= n { -amp * dirs[j].0[i - n] } else { 0.0 },
    );
    let cz = Mat::from_fn(q, 2 * n, |i, j| dirs[i].1[j]);
    let m = StateSpace::new(a, b, cz, Mat::zeros(q, q)).unwrap();
    let params = (0..q)
        .map(|i| param(&format!("k{i}"), 0.0, -1.0, 1.0))
        .collect();
    UncertainSystem::new(m, params, (0..q).collect()).unwrap()
}

#[test]
fn the_margin_certificate_crosses_a_lightly_damped_resonance() {
    // The Hamiltonian of the certificate carries the modes' mirrored pairs, damped far
    // below the imaginary-axis tolerance: taken for crossings, they stopped the sweep at
    // the resonance ("no interval around the frontier").
    let sys = lightly_damped_system(5);
    let k = sys.parameters().len();
    let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
    assert!(
        rs.lower > 0.3 && rs.lower <= rs.upper && rs.upper.is_finite(),
        "[{}, {}]",
        rs.lower,
        rs.upper
    );
    assert!(!rs.certificate.intervals.is_empty());
    // The certified box is stable: points inside it (vertices and random), scaled to
    // just under the lower bound.
    for j in 0..64 {
        let d = skychain_runtime::robust::sample_delta(k, 3, j);
        let d: Vec<f64> = d
            .iter()
            .map(|&x| 0.999 * rs.lower * if j % 2 == 0 { x.signum() } else { x })
            .collect();
        let a = skychain_runtime::analysis::spectral_abscissa(&sys.at_delta(&d).unwrap()).unwrap();
        assert!(a < 0.0, "{d:?}: abscissa {a}");
    }
}

/// The lightly damped draw 11 widened so that its certified margin lower bound is 0.9:
/// a flutter tongue lies inside the box, which the rays miss.
fn flutter_draw() -> UncertainSystem {
    let base = lightly_damped_system(11);
    let scale = robust_stability(&base, &RobstabOptions::default())
        .unwrap()
        .lower
        / 0.9;
    widened(&base, scale)
}

/// `sys` with its parameter box widened `s` times about the nominal (the Δ inputs of `M`
/// scaled by `s`): the margin is divided by `s`.
fn widened(sys: &UncertainSystem, s: f64) -> UncertainSystem {
    let (m, q) = (sys.interconnection(), sys.nchannels());
    let scale = |j: usize| if j < q { s } else { 1.0 };
    let b = Mat::from_fn(m.nstates(), m.ninputs(), |i, j| scale(j) * m.b()[(i, j)]);
    let d = Mat::from_fn(m.noutputs(), m.ninputs(), |i, j| scale(j) * m.d()[(i, j)]);
    let m = StateSpace::new(m.a().to_owned(), b, m.c().to_owned(), d).unwrap();
    UncertainSystem::new(m, sys.parameters().to_vec(), sys.channels().to_vec()).unwrap()
}

/// Branch and bound of the margin, on lightly damped systems widened so that the whole
/// box's lower bound is 80–90 % of what it should answer for, `k_t = min(1, upper / 1.05)`.
/// Splitting into at most 192 sub-boxes per band either certifies that box (the lower bound
/// becomes `k_t`, the partitions tile it, points inside it are stable), or meets a sub-box
/// centre that is unstable: a flutter tongue of the two nearly coincident modes that no ray
/// from the vertices crossed, which lowers the upper bound and is checked by the poles.
/// Which split meets the tongue depends on the order of the partition, which rounding in
/// the peak frequencies changes: on the third system it is the split to 185 boxes (it was
/// 65, and 57 when a given-up sub-box's peak was refined to its end, before the frequency
/// response took its slope from a transposed solve).
#[test]
fn splitting_the_box_certifies_the_margin_or_finds_a_closer_instability() {
    use skychain_runtime::analysis::spectral_abscissa;
    use skychain_runtime::robust::SplitOptions;
    let opts = RobstabOptions {
        split: SplitOptions {
            max_boxes: 192,
            tolerance: 0.05,
        },
        ..Default::default()
    };
    // (draw, whole-box lower bound aimed at, certified expected)
    let cases = [(4, 0.9, true), (0, 0.8, true), (7, 0.9, false)];
    for (t, ratio, certified) in cases {
        let base = lightly_damped_system(t);
        let scale = robust_stability(&base, &RobstabOptions::default())
            .unwrap()
            .lower
            / ratio;
        let sys = widened(&base, scale);
        let k = sys.parameters().len();
        let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
        let kt = (rs.upper / 1.05).min(1.0);
        assert!(
            rs.lower < 0.98 * kt,
            "system {t}: [{}, {}]",
            rs.lower,
            rs.upper
        );
        let split_rs = robust_stability(&sys, &opts).unwrap();
        let split = split_rs.split.as_ref().expect("the box was split");
        assert!(
            (split.scale - kt).abs() <= 1e-12 * kt,
            "{} vs {kt}",
            split.scale
        );
        assert_eq!(split.certified(), certified, "system {t}: {split:?}");
        assert!(split_rs.lower <= split_rs.upper);
        for band in &split.bound.bands {
            let volume: f64 = band
                .boxes
                .iter()
                .map(|b| (0..k).map(|i| b.hi[i] - b.lo[i]).product::<f64>())
                .sum();
            assert!((volume - 2f64.powi(k as i32)).abs() < 1e-12, "{volume}");
        }
        if certified {
            assert_eq!(split_rs.lower, kt, "system {t}, whole box: {}", rs.lower);
            // With k_t = 1 the declared box was certified first and the rays started from
            // 1, not from the whole box's lower bound: the same crossing, bisected to 1e-12.
            let rel = (split_rs.upper - rs.upper).abs() / rs.upper;
            assert!(rel < 1e-9, "system {t}: {} vs {}", split_rs.upper, rs.upper);
            if kt == 1.0 {
                assert!(split_rs.certificate.level <= 1.0);
                assert!(
                    !split_rs.certificate.gaps.is_empty(),
                    "the capped certificate"
                );
            }
            assert!(split.bound.bands.iter().all(|b| b.level() <= 1.0));
        } else {
            assert_eq!(split_rs.lower, rs.lower);
            assert!(split_rs.upper < rs.upper, "system {t}: {}", split_rs.upper);
            let d = split_rs.destabilizing_delta.as_ref().expect("a point");
            let a = spectral_abscissa(&sys.at_delta(d).unwrap()).unwrap();
            assert!(a > 0.0, "system {t}: {d:?}: abscissa {a}");
        }
        // Points inside the certified box are stable.
        for j in 0..200 {
            let d: Vec<f64> = skychain_runtime::robust::sample_delta(k, 5, j)
                .iter()
                .map(|&x| 0.9999 * split_rs.lower * if j % 4 == 0 { x.signum() } else { x })
                .collect();
            let a = spectral_abscissa(&sys.at_delta(&d).unwrap()).unwrap();
            assert!(a < 0.0, "system {t}: {d:?}: abscissa {a}");
        }
    }
}

/// The abscissa ascent of `robstab`'s upper bound reaches a flutter tongue that the rays
/// from the vertices miss: on this lightly damped system (widened so that the certified
/// lower bound is 0.9) the rays alone gave a first destabilising point beyond 1.04, the
/// branch and bound one at 0.995; the ascent gives one under 0.92, checked by its poles,
/// with the lower bound still below it.
#[test]
fn the_abscissa_ascent_finds_a_flutter_tongue() {
    let sys = flutter_draw();
    let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
    assert!(
        rs.lower <= rs.upper && rs.upper < 0.92,
        "[{}, {}]",
        rs.lower,
        rs.upper
    );
    let d = rs
        .destabilizing_delta
        .as_ref()
        .expect("a destabilising point");
    let a = skychain_runtime::analysis::spectral_abscissa(&sys.at_delta(d).unwrap()).unwrap();
    assert!(a > 0.0, "{d:?}: abscissa {a}");
}

/// The robust tuning's stability search (`unstable_points_in_box`, κ = 1) on the widened
/// draw 11: the box's vertices and 64 seeded samples are all stable (the tongue is
/// narrow), and the ascent from them reaches points of the box whose closed loop has a
/// right-half-plane pole.
#[test]
fn the_ascent_from_stable_samples_reaches_an_unstable_point_of_the_box() {
    use skychain_runtime::robust::{sample_delta, unstable_points_in_box};
    let sys = flutter_draw();
    let k = sys.parameters().len();
    let abscissa = |d: &[f64]| {
        skychain_runtime::analysis::spectral_abscissa(&sys.at_delta(d).unwrap()).unwrap()
    };
    let mut starts: Vec<Vec<f64>> = (0..1usize << k)
        .map(|b| {
            (0..k)
                .map(|i| if (b >> i) & 1 == 1 { 1.0 } else { -1.0 })
                .collect()
        })
        .collect();
    starts.extend((0..64).map(|i| sample_delta(k, 3, i)));
    for d in &starts {
        assert!(
            abscissa(d) < 0.0,
            "{d:?} is unstable: the test needs stable starts"
        );
    }
    let found = unstable_points_in_box(&sys, &starts, 1.0).unwrap();
    assert!(!found.is_empty(), "no unstable point reached");
    for d in &found {
        assert!(d.iter().all(|x| x.abs() <= 1.0), "{d:?} outside the box");
        assert!(abscissa(d) > 0.0, "{d:?}: abscissa {}", abscissa(d));
    }
}

/// `sys` with one fast stable pole at `−p` seen by the first Δ channel (a gain of 1e-3 at
/// low frequency): it raises the top of the certificate's frequency grid to `100 p`.
fn with_fast_pole(sys: &UncertainSystem, p: f64) -> UncertainSystem {
    let m = sys.interconnection();
    let (n, mi, po) = (m.nstates(), m.ninputs(), m.noutputs());
    let a = Mat::from_fn(n + 1, n + 1, |i, j| match (i < n, j < n) {
        (true, true) => m.a()[(i, j)],
        (false, false) => -p,
        _ => 0.0,
    });
    let b = Mat::from_fn(n + 1, mi, |i, j| {
        if i < n {
            m.b()[(i, j)]
        } else if j == 0 {
            1e-3 * p
        } else {
            0.0
        }
    });
    let c = Mat::from_fn(po, n + 1, |i, j| {
        if j < n {
            m.c()[(i, j)]
        } else if i == 0 {
            1.0
        } else {
            0.0
        }
    });
    let m = StateSpace::new(a, b, c, m.d().to_owned()).unwrap();
    UncertainSystem::new(m, sys.parameters().to_vec(), sys.channels().to_vec()).unwrap()
}

/// The capped sweep of the branch and bound leaves a gap only around the resonance (1 rad/s)
/// even when a fast pole (1e7 rad/s) puts the top of the frequency grid at 1e9 rad/s: the
/// scan that ends a gap starts where the bound went over the cap (it started at 1e-6 × the
/// grid top, 1000 rad/s here, and the gap ran to there).
#[test]
fn a_fast_pole_does_not_widen_the_gaps_of_the_branch_and_bound() {
    use skychain_runtime::robust::SplitOptions;
    let base = lightly_damped_system(4);
    let scale = robust_stability(&base, &RobstabOptions::default())
        .unwrap()
        .lower
        / 0.9;
    let sys = with_fast_pole(&widened(&base, scale), 1e7);
    let opts = RobstabOptions {
        split: SplitOptions {
            max_boxes: 64,
            tolerance: 0.05,
        },
        ..Default::default()
    };
    let rs = robust_stability(&sys, &opts).unwrap();
    let split = rs.split.as_ref().expect("the box was split");
    assert!(split.certified(), "{split:?}");
    let gaps = &rs.certificate.gaps;
    assert!(!gaps.is_empty());
    for g in gaps {
        assert!(g.lo > 0.5 && g.hi < 2.0, "gap [{}, {}] rad/s", g.lo, g.hi);
    }
}
