//! The eigenvalue route (`skychain_runtime::eig`) on a matrix that sends faer 0.24.4's
//! blocked QR (aggressive early deflation) into an endless loop: a 141-state closed loop
//! met while tuning FIREBall's K1. The computation runs on a thread with a deadline, so a
//! regression fails the test instead of hanging it; the eigenvalues are checked against
//! nalgebra's Francis QR, an independent implementation.

use std::sync::mpsc;
use std::time::Duration;

use faer::{Mat, c64};

fn fixture() -> Mat<f64> {
    let text = include_str!("data/faer_aed_hang_141.txt");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    let n = rows.len();
    assert!(rows.iter().all(|r| r.len() == n));
    Mat::from_fn(n, n, |i, j| rows[i][j])
}

fn sorted(mut v: Vec<c64>) -> Vec<c64> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

#[test]
fn eigenvalues_of_the_faer_aed_matrix_return_and_agree_with_nalgebra() {
    let a = fixture();
    let n = a.nrows();
    assert_eq!(n, 141);
    let (tx, rx) = mpsc::channel();
    let worker = a.clone();
    std::thread::spawn(move || {
        let _ = tx.send(skychain_runtime::eig::real_eigenvalues(
            worker.as_ref(),
            "fixture",
        ));
    });
    let ours = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the eigenvalues did not return within 120 s")
        .expect("eigenvalues");
    assert_eq!(ours.len(), n);
    let na = nalgebra::DMatrix::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let reference: Vec<c64> = nalgebra::linalg::Schur::try_new(na, f64::EPSILON, 100 * n)
        .expect("nalgebra Schur converges")
        .complex_eigenvalues()
        .iter()
        .map(|z| c64::new(z.re, z.im))
        .collect();
    let (ours, reference) = (sorted(ours), sorted(reference));
    let scale = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| a[(i, j)] * a[(i, j)])
        .sum::<f64>()
        .sqrt();
    // The spectra agree; the trace is their sum.
    let trace: f64 = (0..n).map(|i| a[(i, i)]).sum();
    let sum: f64 = ours.iter().map(|z| z.re).sum();
    assert!(
        (sum - trace).abs() <= 1e-9 * scale,
        "Σλ = {sum}, trace = {trace}"
    );
    let abscissa = ours.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    let ref_abscissa = reference
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (abscissa - ref_abscissa).abs() <= 1e-8 * scale,
        "spectral abscissa {abscissa} vs nalgebra {ref_abscissa}"
    );
    // Each of our eigenvalues is close to one of nalgebra's (relative to ‖A‖_F; clustered
    // eigenvalues of a nonnormal matrix are only that accurate).
    for z in &ours {
        let d = reference
            .iter()
            .map(|w| (z - w).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= 1e-6 * scale,
            "eigenvalue {z:?} is {d} away from nalgebra's"
        );
    }
}
