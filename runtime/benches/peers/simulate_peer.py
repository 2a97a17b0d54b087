"""Peer of `skychain simulate`: the same nominal FIREBall closed loop simulated with
python-control's `forced_response` and with scipy's `dlsim` on its zero-order-hold
discretisation, for the same duration and rate, under seeded held white noises.

The system is what `skychain export FILE --what closed-loop --format npz` writes: the
uncertain closed loop, closed here at delta = 0 (the nominal point) and restricted to the
noise inputs (d, n) and to the outputs e (LOS error) and theta_p (gondola angles), as
`skychain simulate` does. skychain also removes the exact s = 0 poles hidden from those
outputs before discretising (129 states instead of 157 here); the peer keeps them, which
costs it about (157/129)^2 = 1.5x in the time loop: the ratio is quoted with that caveat.

Run (same sitting as skychain):
    skychain export models/fireball.chain --what closed-loop --format npz --out /tmp/fb.npz
    OPENBLAS_NUM_THREADS=1 python3 runtime/benches/peers/simulate_peer.py /tmp/fb.npz --duration 3600
Prints one JSON object: seconds of each method (median of --repeat runs) and the RMS of e.
"""
import argparse
import json
import statistics
import time

import numpy as np


def nominal_subsystem(path):
    z = np.load(path)
    q = int(z["n_delta"])
    a, b, c, d = z["A"], z["B"], z["C"], z["D"]
    ins, outs = list(z["inputs"]), list(z["outputs"])
    # delta = 0: the Delta channels are open, so M22 is the nominal system.
    b, c, d = b[:, q:], c[q:, :], d[q:, q:]
    ins, outs = ins[q:], outs[q:]
    u = [i for i, n in enumerate(ins) if n.startswith("in:d[") or n.startswith("in:n[")]
    y = [i for i, n in enumerate(outs) if n.startswith("sig:e[") or n.startswith("mech:theta_p.")]
    return a, b[:, u], c[y, :], d[np.ix_(y, u)], [outs[i] for i in y]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("npz")
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    import control
    import scipy.signal

    a, b, c, d, names = nominal_subsystem(args.npz)
    ts = 1.0 / args.rate
    steps = int(round(args.duration * args.rate))
    t = np.arange(steps) * ts
    rng = np.random.default_rng(1)
    # Unit-intensity white noise held over each step: variance = rate.
    u = rng.standard_normal((b.shape[1], steps)) * np.sqrt(args.rate)

    def timed(f):
        out, times = None, []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            out = f()
            times.append(time.perf_counter() - t0)
        return out, statistics.median(times)

    sys_c = control.ss(a, b, c, d)
    fr, t_fr = timed(lambda: control.forced_response(sys_c, T=t, U=u).outputs)
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), ts, method="zoh")
    dl, t_dl = timed(lambda: scipy.signal.dlsim((ad, bd, cd, dd, ts), u.T)[1])
    e_rows = [i for i, n in enumerate(names) if n.startswith("sig:e[")]
    print(json.dumps({
        "states": int(a.shape[0]),
        "steps": steps,
        "forced_response_seconds": t_fr,
        "dlsim_seconds": t_dl,
        "e_rms_rad": [float(np.sqrt(np.mean(dl[:, i] ** 2))) for i in e_rows],
        "versions": {"control": control.__version__, "numpy": np.__version__},
    }))


if __name__ == "__main__":
    main()
