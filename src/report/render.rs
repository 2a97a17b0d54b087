//! The study's results as a document: which sections, tables and figures the report has and
//! what each says, read from the steps' JSON (the keys each command documents). A value the
//! command reported as `null` (an infinite γ, a bound not computed) reads "—"; a step that
//! failed reads as its error message in its own section.

use std::path::Path;

use serde_json::Value;

use super::doc::Block;
use super::{ControllerStudy, Outcome, Study};
use crate::numfmt::sig;

/// `x` to `d` significant digits, or "—" for a null / missing value.
fn num(v: Option<&Value>, d: usize) -> String {
    v.and_then(Value::as_f64)
        .map_or_else(|| "—".to_string(), |x| sig(x, d))
}

/// The `i`-th number of the array `key` of `v`.
fn at<'a>(v: &'a Value, key: &str, i: usize) -> Option<&'a Value> {
    v.get(key).and_then(|a| a.get(i))
}

fn strings(v: &Value, key: &str) -> Vec<String> {
    v.get(key)
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// The SVG files among a step's `plots`, relative to the report's directory, with their
/// file stems.
fn svg_figures(o: &Outcome, dir: &Path) -> Vec<(String, String)> {
    let Some(v) = o.value() else {
        return Vec::new();
    };
    strings(v, "plots")
        .into_iter()
        .filter(|p| p.ends_with(".svg"))
        .map(|p| {
            let path = Path::new(&p);
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let rel = path
                .strip_prefix(dir)
                .map_or_else(|_| p.clone(), |r| r.display().to_string());
            (rel, stem)
        })
        .collect()
}

fn failure(o: &Outcome) -> Block {
    Block::Para(format!(
        "Not available: `skychain {}` failed: {}",
        o.args.join(" "),
        o.result.as_ref().err().map_or("", String::as_str)
    ))
}

pub fn document(study: &Study, dir: &Path) -> Vec<Block> {
    let mut b = vec![
        Block::Heading(1, format!("{}: robust pointing study", study.title)),
        Block::Para(format!(
            "Model `{}` ({}). Produced by `skychain report` (skychain {}), seed {}, {} random samples of the uncertain parameters. Every number below is what the named command printed in this run (its JSON is in data/); every figure was drawn by this run.",
            study.model,
            study.summary,
            env!("CARGO_PKG_VERSION"),
            study.seed,
            study.samples
        )),
    ];
    b.extend(headline(study));

    b.push(Block::Heading(2, "1. Flight chain: open-loop modes".into()));
    match &study.modes {
        None => b.push(Block::Para(
            "The model has no flight chain (no rigid body).".into(),
        )),
        Some(o) => b.extend(modes(o)),
    }

    b.push(Block::Heading(2, "2. Uncertain model: the LFT".into()));
    match &study.lft {
        None => b.push(Block::Para(
            "The model has no flight chain: its uncertainty is in its transfer functions only."
                .into(),
        )),
        Some(o) => b.extend(lft(o)),
    }

    b.push(Block::Heading(2, "3. Platform motion".into()));
    let psd: Vec<_> = svg_figures(&study.initial.simulate, dir)
        .into_iter()
        .filter(|(_, stem)| stem.starts_with("gondola_psd"))
        .collect();
    if psd.is_empty() {
        b.push(Block::Para(
            "No gondola-angle PSD: the simulation failed or the model has no `theta_p` output group.".into(),
        ));
    } else {
        b.push(Block::Para(format!(
            "One-sided PSD of the gondola angles in closed loop with the initial controller: the {} s seeded simulation (Welch) against the model's prediction for white inputs.",
            num(study.initial.simulate.value().and_then(|v| v.get("duration")), 6)
        )));
        for (rel, stem) in psd {
            let axis = stem.trim_start_matches("gondola_psd");
            b.push(Block::Figure(
                rel,
                format!("PSD of the gondola angle, axis {axis} (rad²/Hz)"),
            ));
        }
    }

    b.push(Block::Heading(
        2,
        "4. Requirements: γ of each controller".into(),
    ));
    b.extend(gamma_table(study));
    b.extend(stability(study));
    if let Some(o) = &study.initial.robust
        && let Some(v) = o.value()
    {
        b.extend(worst_parameters(v, "initial controller"));
    }

    if let Some(o) = &study.tune {
        b.push(Block::Heading(2, "5. Robust tuning".into()));
        b.extend(tuning(o));
        if let Some(t) = &study.tuned
            && let Some(o) = &t.robust
            && let Some(v) = o.value()
        {
            b.extend(worst_parameters(v, "tuned controller"));
        }
    }

    b.push(Block::Heading(
        2,
        "6. Singular values over the samples".into(),
    ));
    for (name, c) in controllers(study) {
        match c.analyze.value() {
            None => b.push(failure(&c.analyze)),
            Some(_) => {
                for (rel, stem) in svg_figures(&c.analyze, dir) {
                    b.push(Block::Figure(
                        rel,
                        format!(
                            "{name}: σ_max of the weighted transfer of `{stem}`, nominal and {} samples",
                            study.samples
                        ),
                    ));
                }
            }
        }
    }

    b.push(Block::Heading(
        2,
        "7. Time domain: line-of-sight error".into(),
    ));
    b.extend(pointing(study, dir));

    b.push(Block::Heading(2, "8. Reproduce".into()));
    b.push(Block::Para(
        "Each step of this report is one command (run from the directory the report was made in):"
            .into(),
    ));
    let outcomes = study.outcomes();
    b.push(Block::Code(
        outcomes
            .iter()
            .map(|o| format!("skychain {}", o.args.join(" ")))
            .collect::<Vec<_>>()
            .join("\n"),
    ));
    b.push(Block::Table(
        vec!["step".into(), "result".into(), "seconds".into()],
        outcomes
            .iter()
            .map(|o| {
                vec![
                    o.key.to_string(),
                    if o.result.is_ok() { "ok" } else { "failed" }.to_string(),
                    format!("{:.1}", o.seconds),
                ]
            })
            .collect(),
    ));
    b
}

/// The controllers studied, with their labels.
fn controllers(study: &Study) -> Vec<(&'static str, &ControllerStudy)> {
    let mut v = vec![("initial controller", &study.initial)];
    if let Some(t) = &study.tuned {
        v.push(("tuned controller", t));
    }
    v
}

/// The study's answer in a few lines: the largest γ found per controller.
fn headline(study: &Study) -> Vec<Block> {
    let mut lines = Vec::new();
    for (name, c) in controllers(study) {
        let Some(a) = c.analyze.value() else {
            continue;
        };
        let reqs = strings(a, "requirements");
        let worst: Vec<String> = reqs
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let lower = c
                    .robust
                    .as_ref()
                    .and_then(Outcome::value)
                    .and_then(|v| v.get("requirements"))
                    .and_then(|a| a.get(i))
                    .and_then(|x| x.get("lower"));
                let best = match (
                    at(a, "gamma_sampled_max", i).and_then(Value::as_f64),
                    lower.and_then(Value::as_f64),
                ) {
                    (Some(s), Some(l)) => Some(s.max(l)),
                    (s, l) => s.or(l),
                };
                format!("{r} {}", best.map_or("∞".into(), |x| sig(x, 4)))
            })
            .collect();
        lines.push(format!(
            "{name}: largest γ found over the box (samples and worst-case search) {}; stable at nominal: {}.",
            worst.join(", "),
            if a.get("stable_nominal").and_then(Value::as_bool) == Some(true) {
                "yes"
            } else {
                "NO"
            }
        ));
    }
    if lines.is_empty() {
        Vec::new()
    } else {
        vec![Block::Para(lines.join(" "))]
    }
}

fn modes(o: &Outcome) -> Vec<Block> {
    let Some(v) = o.value() else {
        return vec![failure(o)];
    };
    let rows: Vec<Vec<String>> = v
        .get("modes")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .enumerate()
                .map(|(i, m)| {
                    let omega = m.get("omega").and_then(Value::as_f64).unwrap_or(f64::NAN);
                    let kind = m.get("kind").and_then(Value::as_str).unwrap_or("");
                    // A rigid-body λ is zero up to rounding: no frequency, period or ζ; a
                    // real λ (overdamped) has a ζ but no period.
                    let rigid = kind == "rigid-body";
                    let oscillating = !rigid
                        && omega > 0.0
                        && m.get("im")
                            .and_then(Value::as_f64)
                            .is_some_and(|im| im > 0.0);
                    vec![
                        (i + 1).to_string(),
                        if rigid { "0".into() } else { sig(omega, 5) },
                        if oscillating {
                            sig(omega / std::f64::consts::TAU, 4)
                        } else {
                            "—".into()
                        },
                        if oscillating {
                            sig(std::f64::consts::TAU / omega, 4)
                        } else {
                            "—".into()
                        },
                        if rigid {
                            "—".into()
                        } else {
                            num(m.get("zeta"), 4)
                        },
                        kind.to_string(),
                    ]
                })
                .collect()
        })
        .unwrap_or_default();
    vec![
        Block::Para(format!(
            "Eigenvalues λ of the linearised chain at the nominal parameters (`skychain modes`): natural frequency ω = |λ|, damping ratio ζ = −Re λ/|λ| (the period is that of an oscillating mode; ζ = 1 is an overdamped, real one); {} modes.",
            rows.len()
        )),
        Block::Table(
            ["#", "ω (rad/s)", "f (Hz)", "period (s)", "ζ", "kind"]
                .map(String::from)
                .to_vec(),
            rows,
        ),
    ]
}

fn lft(o: &Outcome) -> Vec<Block> {
    let Some(v) = o.value() else {
        return vec![failure(o)];
    };
    let rows: Vec<Vec<String>> = v
        .get("blocks")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .map(|blk| {
                    let name = blk.get("name").and_then(Value::as_str).unwrap_or("");
                    let angle = blk.get("angle").and_then(Value::as_bool) == Some(true);
                    vec![
                        if angle {
                            format!("{name} (tan θ/2)")
                        } else {
                            name.to_string()
                        },
                        blk.get("unit")
                            .and_then(Value::as_str)
                            .unwrap_or("")
                            .to_string(),
                        num(blk.get("nominal"), 6),
                        format!(
                            "[{}, {}]",
                            num(blk.get("lower"), 6),
                            num(blk.get("upper"), 6)
                        ),
                        num(blk.get("repetitions"), 6),
                        num(blk.get("naive"), 6),
                    ]
                })
                .collect()
        })
        .unwrap_or_default();
    vec![
        Block::Para(format!(
            "The linearised chain as F_u(M(s), Δ), exact over the whole parameter box (`skychain lft`): M has {} states; Δ = diag(δ_i I_r_i) has {} channels, against {} for a naive entry-by-entry realisation of the same model.",
            num(v.get("states"), 6),
            num(v.get("total"), 6),
            num(v.get("naive_total"), 6)
        )),
        Block::Table(
            [
                "parameter",
                "unit",
                "nominal",
                "range",
                "repetitions",
                "naive",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        ),
    ]
}

fn gamma_table(study: &Study) -> Vec<Block> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    for (name, c) in controllers(study) {
        let Some(a) = c.analyze.value() else {
            notes.push(failure(&c.analyze));
            continue;
        };
        let robust = c.robust.as_ref().and_then(Outcome::value);
        if let Some(o) = &c.robust
            && o.result.is_err()
        {
            notes.push(failure(o));
        }
        for (i, req) in strings(a, "requirements").iter().enumerate() {
            let r = robust
                .and_then(|v| v.get("requirements"))
                .and_then(|x| x.get(i));
            rows.push(vec![
                name.to_string(),
                req.clone(),
                num(at(a, "gamma_nominal", i), 4),
                num(at(a, "gamma_sampled_max", i), 4),
                num(r.and_then(|x| x.get("lower")), 4),
                num(r.and_then(|x| x.get("upper")), 4),
                num(r.and_then(|x| x.get("omega")), 4),
            ]);
        }
    }
    let mut out = vec![
        Block::Para(format!(
            "γ is the weighted H∞ norm of each requirement's transfer (a requirement holds when γ < 1, or below its bound). Nominal: at the nominal parameters. Sampled: the largest over the nominal and {} seeded random samples (`skychain analyze`). Worst case: the worst-case-gain search over the box (`skychain robust`, a lower bound attained at the listed frequency){}; — when not computed.",
            study.samples,
            if study.upper {
                ", and its certified mixed-μ upper bound"
            } else {
                "; upper bounds were not asked for (`--upper`)"
            }
        )),
        Block::Table(
            [
                "controller",
                "requirement",
                "nominal",
                "sampled max",
                "worst case ≥",
                "worst case ≤",
                "at ω (rad/s)",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        ),
    ];
    out.extend(notes);
    out
}

fn stability(study: &Study) -> Vec<Block> {
    let mut lines = Vec::new();
    for (name, c) in controllers(study) {
        let Some(a) = c.analyze.value() else {
            continue;
        };
        let mut line = format!(
            "{name}: closed loop of {} states, stable at nominal: {}, stable at {} % of the samples",
            num(a.get("states"), 6),
            if a.get("stable_nominal").and_then(Value::as_bool) == Some(true) {
                "yes"
            } else {
                "NO"
            },
            a.get("stable_fraction")
                .and_then(Value::as_f64)
                .map_or("—".into(), |f| sig(100.0 * f, 4))
        );
        if let Some(m) = c
            .robust
            .as_ref()
            .and_then(Outcome::value)
            .and_then(|v| v.get("stability_margin"))
            .filter(|m| !m.is_null())
        {
            line.push_str(&format!(
                "; robust stability margin in [{}, {}] (1 = the declared ranges) at {} rad/s",
                num(m.get("lower"), 4),
                num(m.get("upper"), 4),
                num(m.get("omega"), 4)
            ));
        } else if let Some(e) = c
            .robust
            .as_ref()
            .and_then(Outcome::value)
            .and_then(|v| v.get("stability_error"))
            .and_then(Value::as_str)
        {
            line.push_str(&format!("; robust stability margin not computed: {e}"));
        }
        line.push('.');
        lines.push(line);
    }
    lines.into_iter().map(Block::Para).collect()
}

/// The parameter point that attains each worst case, one column per requirement.
fn worst_parameters(robust: &Value, label: &str) -> Vec<Block> {
    let Some(reqs) = robust.get("requirements").and_then(Value::as_array) else {
        return Vec::new();
    };
    let names: Vec<String> = reqs
        .first()
        .and_then(|r| r.get("worst"))
        .and_then(Value::as_object)
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    if names.is_empty() {
        return Vec::new();
    }
    let mut head = vec!["parameter (SI)".to_string()];
    head.extend(reqs.iter().map(|r| {
        r.get("name")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string()
    }));
    let rows = names
        .iter()
        .map(|p| {
            let mut row = vec![p.clone()];
            row.extend(
                reqs.iter()
                    .map(|r| num(r.get("worst").and_then(|w| w.get(p)), 5)),
            );
            row
        })
        .collect();
    vec![
        Block::Para(format!(
            "Worst-case parameters of the {label} (physical values, radians for angles):"
        )),
        Block::Table(head, rows),
    ]
}

fn coefficients(v: Option<&Value>) -> String {
    v.and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .map(|x| num(Some(x), 5))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default()
}

fn tuning(o: &Outcome) -> Vec<Block> {
    let Some(v) = o.value() else {
        return vec![failure(o)];
    };
    let Some(stage) = v
        .get("stages")
        .and_then(Value::as_array)
        .and_then(|s| s.last())
    else {
        return vec![Block::Para("The tuning reported no stage.".into())];
    };
    let reqs = strings(v, "requirements");
    let gammas: Vec<String> = reqs
        .iter()
        .enumerate()
        .map(|(i, r)| format!("{r} {}", num(at(stage, "gamma", i), 4)))
        .collect();
    let flag = |k: &str| stage.get(k).and_then(Value::as_bool) == Some(true);
    let mut out = vec![Block::Para(format!(
        "`skychain tune` (structured robust H∞ tuning over the uncertain box, the active-scenario loop of systune): {} iterations, {} norm evaluations, {} rounds, {} active scenarios, {} s; converged: {}; every constraint met on the {} checked points: {}; stable at all of them: {}. Worst case over the checked points: {}.",
        num(stage.get("iterations"), 6),
        num(stage.get("norm_evaluations"), 8),
        stage
            .get("rounds")
            .and_then(Value::as_array)
            .map_or(0, Vec::len),
        num(stage.get("active_scenarios"), 4),
        num(stage.get("seconds"), 4),
        if flag("converged") { "yes" } else { "no" },
        num(stage.get("checked_points"), 6),
        if flag("feasible") { "yes" } else { "NO" },
        if flag("stable") { "yes" } else { "NO" },
        gammas.join(", ")
    ))];
    let rows: Vec<Vec<String>> = stage
        .get("parameters")
        .and_then(Value::as_array)
        .map(|ps| {
            ps.iter()
                .map(|p| {
                    let name = p
                        .get("name")
                        .and_then(Value::as_str)
                        .unwrap_or("")
                        .to_string();
                    let value = match p.get("value") {
                        Some(x) => num(Some(x), 6),
                        None => format!(
                            "num [{}] / den [{}]",
                            coefficients(p.get("num")),
                            coefficients(p.get("den"))
                        ),
                    };
                    vec![name, value]
                })
                .collect()
        })
        .unwrap_or_default();
    out.push(Block::Table(
        vec![
            "tuned element".into(),
            "value (descending powers of s)".into(),
        ],
        rows,
    ));
    out
}

fn pointing(study: &Study, dir: &Path) -> Vec<Block> {
    let mut rows = Vec::new();
    let mut figures = Vec::new();
    let mut notes = Vec::new();
    let mut window = None;
    for (name, c) in controllers(study) {
        let Some(s) = c.simulate.value() else {
            notes.push(failure(&c.simulate));
            continue;
        };
        window = window.or_else(|| s.get("window_s").and_then(Value::as_f64));
        let axes = s
            .get("rpe_arcsec")
            .and_then(Value::as_array)
            .map_or(0, Vec::len);
        for i in 0..axes {
            rows.push(vec![
                name.to_string(),
                (i + 1).to_string(),
                num(at(s, "ape_arcsec", i), 4),
                num(at(s, "ape_p997_arcsec", i), 4),
                num(at(s, "ape_predicted_arcsec", i), 4),
                num(at(s, "rpe_arcsec", i), 4),
                num(at(s, "rpe_p997_arcsec", i), 4),
                num(at(s, "rpe_predicted_arcsec", i), 4),
            ]);
        }
        for (rel, stem) in svg_figures(&c.simulate, dir) {
            if stem == "los_error" {
                figures.push(Block::Figure(
                    rel,
                    format!("{name}: LOS error over time (arcsec)"),
                ));
            }
        }
    }
    let mut out = vec![
        Block::Para(format!(
            "Seeded simulation of the nominal closed loop under its noises (`skychain simulate`): absolute (APE) and relative pointing errors (RPE, windows of {} s) per LOS axis in arcsec, RMS and 99.73 % percentile, beside their frequency-domain prediction.",
            window.map_or("—".into(), |w| sig(w, 4))
        )),
        Block::Table(
            [
                "controller",
                "axis",
                "APE rms",
                "APE 99.73 %",
                "APE predicted",
                "RPE rms",
                "RPE 99.73 %",
                "RPE predicted",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        ),
    ];
    out.extend(notes);
    out.extend(figures);
    out
}
