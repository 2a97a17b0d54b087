//! H∞ norms of the reference systems in `tests/data/hinf/*.json` against SLICOT AB13DD
//! (slycot 0.7.1, tol 1e-10): value to relative 1e-8, peak frequency to relative 1e-6.

use std::path::PathBuf;

use skychain_runtime::StateSpace;
use skychain_runtime::norms::{NormStatus, hinf_norm};

struct Reference {
    name: String,
    sys: StateSpace,
    hinf: f64,
    omega_peak: f64,
}

fn rows(v: &serde_json::Value, key: &str) -> Vec<Vec<f64>> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("key {key} is an array"))
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap_or_else(|| panic!("{key} rows are arrays"))
                .iter()
                .map(|x| x.as_f64().expect("entries are numbers"))
                .collect()
        })
        .collect()
}

fn load() -> Vec<Reference> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/hinf");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("reference directory exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path).expect("readable file");
            let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
            let sys = StateSpace::from_rows(
                &rows(&v, "A"),
                &rows(&v, "B"),
                &rows(&v, "C"),
                &rows(&v, "D"),
            )
            .expect("consistent system");
            Reference {
                name: path.file_stem().unwrap().to_string_lossy().into_owned(),
                sys,
                hinf: v["hinf"].as_f64().expect("hinf"),
                omega_peak: v["omega_peak"].as_f64().expect("omega_peak"),
            }
        })
        .collect()
}

#[test]
fn matches_slicot_ab13dd() {
    let refs = load();
    assert!(refs.len() >= 5, "expected flex3, n10, n50, n100, n200");
    for r in &refs {
        let t = std::time::Instant::now();
        let h = hinf_norm(&r.sys).expect("H∞ norm");
        let dt = t.elapsed();
        let rel = (h.value - r.hinf).abs() / r.hinf;
        let relw = (h.omega_peak - r.omega_peak).abs() / r.omega_peak;
        eprintln!(
            "{}: n = {}, ours {:.15e} at {:.15e}, SLICOT {:.15e} at {:.15e}: rel {rel:.2e}, ω rel {relw:.2e}, {} iterations, {dt:?}",
            r.name,
            r.sys.nstates(),
            h.value,
            h.omega_peak,
            r.hinf,
            r.omega_peak,
            h.iterations
        );
        assert_eq!(h.status, NormStatus::Finite);
        assert!(rel <= 1e-8, "{}: H∞ {} vs {}", r.name, h.value, r.hinf);
        assert!(
            relw <= 1e-6,
            "{}: ω_peak {} vs {}",
            r.name,
            h.omega_peak,
            r.omega_peak
        );
    }
}
