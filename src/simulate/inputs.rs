//! The exogenous inputs of `skychain simulate` as the user names them: `--noise
//! GROUP[=RATES]` (the noise groups and their rates, with FIREBall's default), `--step
//! GROUP=A[,…][@T]` and `--input GROUP=PATH.csv` (a recorded input, read and checked with
//! file, line and column in every error). The semantics are in the command's
//! documentation (`super`).

use std::path::{Path, PathBuf};

use skychain_runtime::plant::GeneralizedPlant;

/// A parsed `--step GROUP=A[,…][@T]`.
pub(super) struct StepInput {
    pub(super) group: String,
    pub(super) start: usize,
    pub(super) amplitude: Vec<f64>,
    pub(super) t0: f64,
}

pub(super) fn step_spec(plant: &GeneralizedPlant, spec: &str) -> Result<StepInput, String> {
    let (name, rest) = spec
        .split_once('=')
        .ok_or_else(|| format!("--step {spec}: expected GROUP=A[,A2,…][@T]"))?;
    let name = name.trim();
    let g = plant.exogenous_group(name).ok_or_else(|| {
        let names: Vec<&str> = plant.exogenous.iter().map(|g| g.name.as_str()).collect();
        format!(
            "--step {spec}: no exogenous group `{name}` (the model has: {})",
            names.join(", ")
        )
    })?;
    let (amps, t0) = match rest.split_once('@') {
        Some((a, t)) => (a, t.trim()),
        None => (rest, "0"),
    };
    let number = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("--step {spec}: `{}` is not a finite number", x.trim()))
    };
    let t0 = number(t0)?;
    let v: Vec<f64> = amps.split(',').map(number).collect::<Result<_, _>>()?;
    let amplitude = match v.len() {
        1 => vec![v[0]; g.len],
        n if n == g.len => v,
        n => {
            return Err(format!(
                "--step {spec}: {n} amplitudes for the {} channels of `{name}`",
                g.len
            ));
        }
    };
    Ok(StepInput {
        group: name.to_string(),
        start: g.start,
        amplitude,
        t0,
    })
}

/// A parsed `--input GROUP=PATH.csv`.
pub(super) struct RecordedInput {
    pub(super) group: String,
    pub(super) path: PathBuf,
    pub(super) start: usize,
    pub(super) channels: usize,
    pub(super) times: Vec<f64>,
    pub(super) values: Vec<Vec<f64>>,
}

pub(super) fn input_spec(plant: &GeneralizedPlant, spec: &str) -> Result<RecordedInput, String> {
    let (name, path) = spec
        .split_once('=')
        .ok_or_else(|| format!("--input {spec}: expected GROUP=PATH.csv"))?;
    let (name, path) = (name.trim(), path.trim());
    let g = plant.exogenous_group(name).ok_or_else(|| {
        let names: Vec<&str> = plant.exogenous.iter().map(|g| g.name.as_str()).collect();
        format!(
            "--input {spec}: no exogenous group `{name}` (the model has: {})",
            names.join(", ")
        )
    })?;
    if path.is_empty() {
        return Err(format!("--input {spec}: expected GROUP=PATH.csv (no path)"));
    }
    let path = PathBuf::from(path);
    let (times, values) = read_record(&path, name, g.len)?;
    Ok(RecordedInput {
        group: name.to_string(),
        path,
        start: g.start,
        channels: g.len,
        times,
        values,
    })
}

/// Reads a recorded input for the `channels` channels of the group `group`: a header row,
/// then rows `t,v1,…,v_channels` (see the module documentation). Every error names the
/// file, and the line and column (1-based) when it is about one cell.
fn read_record(
    path: &Path,
    group: &str,
    channels: usize,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), String> {
    let file = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("--input {group}={file}: cannot read the file: {e}"))?;
    let want = 1 + channels;
    let mut header: Option<Vec<String>> = None;
    let mut times: Vec<f64> = Vec::new();
    let mut values: Vec<Vec<f64>> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let at = format!("{file}:{}", i + 1);
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some(head) = &header else {
            if fields.iter().all(|f| f.parse::<f64>().is_ok()) {
                return Err(format!(
                    "{at}: expected a header row (`t_s` then one name per channel of `{group}`), found numbers only: `{line}`"
                ));
            }
            if fields.len() != want {
                return Err(format!(
                    "{at}: the header has {} columns, expected {want} (time, then the {channels} channels of `{group}`)",
                    fields.len()
                ));
            }
            header = Some(fields.iter().map(|f| f.to_string()).collect());
            continue;
        };
        if fields.len() != want {
            return Err(format!(
                "{at}: {} columns, expected {want} (time, then the {channels} channels of `{group}`)",
                fields.len()
            ));
        }
        let mut row = Vec::with_capacity(channels);
        for (c, f) in fields.iter().enumerate() {
            let v = f.parse::<f64>().map_err(|_| {
                format!(
                    "{at}: column {} (`{}`): `{f}` is not a number",
                    c + 1,
                    head[c]
                )
            })?;
            if !v.is_finite() {
                return Err(format!(
                    "{at}: column {} (`{}`): `{f}` is not finite",
                    c + 1,
                    head[c]
                ));
            }
            if c == 0 {
                if let Some(&prev) = times.last()
                    && v <= prev
                {
                    return Err(format!(
                        "{at}: column 1 (`{}`): times must increase strictly ({v} s after {prev} s)",
                        head[0]
                    ));
                }
                times.push(v);
            } else {
                row.push(v);
            }
        }
        values.push(row);
    }
    if header.is_none() {
        return Err(format!(
            "--input {group}={file}: the file is empty (expected a header row, then rows `t_s,v1,…`)"
        ));
    }
    if times.is_empty() {
        return Err(format!(
            "--input {group}={file}: no sample after the header (expected rows `t_s,v1,…`)"
        ));
    }
    Ok((times, values))
}

/// The noise groups and per-channel rates (Hz), from `--noise` or the default.
pub(super) fn noise_spec(
    plant: &GeneralizedPlant,
    specs: &[String],
    rate: f64,
) -> Result<Vec<(String, Vec<f64>)>, String> {
    let mut out = Vec::new();
    if specs.is_empty() {
        for g in &plant.exogenous {
            match g.name.as_str() {
                "d" => out.push((g.name.clone(), vec![rate; g.len])),
                "n" if g.len == 6 => {
                    out.push((g.name.clone(), vec![200.0, 200.0, 200.0, 30.0, 30.0, 30.0]))
                }
                "n" => out.push((g.name.clone(), vec![rate; g.len])),
                _ => {}
            }
        }
        if out.is_empty() {
            return Err("the model has no exogenous group `d` or `n`: name the noise inputs with --noise GROUP[=RATES]".into());
        }
        return Ok(out);
    }
    for s in specs {
        let (name, rates) = match s.split_once('=') {
            Some((n, r)) => (n.trim(), Some(r)),
            None => (s.trim(), None),
        };
        let g = plant.exogenous_group(name).ok_or_else(|| {
            let names: Vec<&str> = plant.exogenous.iter().map(|g| g.name.as_str()).collect();
            format!(
                "--noise {s}: no exogenous group `{name}` (the model has: {})",
                names.join(", ")
            )
        })?;
        let rates: Vec<f64> = match rates {
            None => vec![rate; g.len],
            Some(r) => {
                let v: Vec<f64> = r
                    .split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("--noise {s}: {e}"))?;
                match v.len() {
                    1 => vec![v[0]; g.len],
                    n if n == g.len => v,
                    n => {
                        return Err(format!(
                            "--noise {s}: {n} rates for the {} channels of `{name}`",
                            g.len
                        ));
                    }
                }
            }
        };
        if let Some(r) = rates.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
            return Err(format!("--noise {s}: rate {r} is not positive"));
        }
        out.push((name.to_string(), rates));
    }
    Ok(out)
}
