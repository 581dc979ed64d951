"""Benchmark of the SFA engine: ours vs MDP (and sklearn-sfa 0.1.6 if installed), side by side.

Run:  .venv/bin/python benchmarks/bench_sfa.py [--quick] [--no-hierarchy] [--n-rotations K]

Paper sizes: the Fourier model's training set of 9 conditions x 279 images = 2511 samples of
450 features -> linear SFA 20 -> quadratic expansion (230) -> SFA 8. The data are a smooth
random-walk-ish mixture (30 latent random walks, mixed into 450 channels, plus noise). Times are
the best of ``--repeats`` runs, ours and MDP's in alternation (:func:`paired_best`); every library
runs on the same data in the same process.
Then the hierarchical network on 9 x 279 synthetic smooth 600 x 60 panoramas: training time,
per-frame execution time and peak resident memory (ru_maxrss).

Optional extra: ``.venv/bin/pip install -c requirements.lock -r benchmarks/requirements-bench.txt``.
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
import time
import warnings

# sfaloc before numpy: its import pins the numeric kernels (sfaloc.numerics), which numpy reads
# when it loads; imported after numpy, both libraries would be timed on the machine's own kernels
from sfaloc import atomic

import numpy as np  # noqa: E402

warnings.filterwarnings("ignore")
from sfaloc.sfa.mdp_compat import mdp  # noqa: E402
from sfaloc.sfa import LinearSFA, QuadraticSFA, TwoStepSFA  # noqa: E402

try:
    from sksfa import SFA as SkSFA  # noqa: E402
    from sklearn.pipeline import make_pipeline  # noqa: E402
    from sklearn.preprocessing import PolynomialFeatures  # noqa: E402
except ImportError:  # pragma: no cover
    SkSFA = None


def best_time(fn, repeats):
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def paired_best(fa, fb, repeats):
    """(best time of ``fa``, its last result, best time of ``fb``, its last result), the two run in
    alternation, ``repeats`` times each. In alternation, not one after the other: a process's first
    fits run slower (its heap still grows, so fresh arrays cost page faults) and whichever library
    was timed first paid for that (ours, by 30 % on the linear model: 60 against 46 ms here)."""
    ta = tb = np.inf
    ra = rb = None
    for _ in range(repeats):
        t = time.perf_counter()
        ra = fa()
        ta = min(ta, time.perf_counter() - t)
        t = time.perf_counter()
        rb = fb()
        tb = min(tb, time.perf_counter() - t)
    return ta, ra, tb, rb


def abscorr(a, b):
    return np.array([abs(np.corrcoef(a[:, k], b[:, k])[0, 1]) for k in range(a.shape[1])])


def paper_data(rng, n=2511, d=450, latent=30):
    z = np.cumsum(rng.standard_normal((n, latent)), axis=0)
    z /= z.std(axis=0)
    return z @ rng.standard_normal((latent, d)) + 0.3 * rng.standard_normal((n, d))


def mdp_linear(x, k):
    node = mdp.nodes.SFANode(output_dim=k)
    node.train(x)
    node.stop_training()
    return node


def mdp_flow(nodes, x):
    f = mdp.Flow(nodes)
    f.train(x)
    return f


def bench_models(x, repeats):
    rows = []
    cases = [
        ("linear 450->20", lambda: LinearSFA(20).fit(x), lambda: mdp_linear(x, 20),
         (lambda: SkSFA(n_components=20).fit(x)) if SkSFA else None, None),
        ("quadratic 20->230->8", None, None, None, "quad"),
        ("two-step 450->20->Q->8", lambda: TwoStepSFA(20, 8).fit(x),
         lambda: mdp_flow([mdp.nodes.SFANode(output_dim=20), mdp.nodes.QuadraticExpansionNode(),
                           mdp.nodes.SFANode(output_dim=8)], x),
         (lambda: make_pipeline(SkSFA(n_components=20), PolynomialFeatures(2, include_bias=False),
                                SkSFA(n_components=8)).fit(x)) if SkSFA else None, None),
    ]
    x20 = LinearSFA(20).fit(x).transform(x)
    for name, ours, theirs, sk, special in cases:
        data = x
        if special == "quad":
            data = x20
            ours = lambda: QuadraticSFA(8).fit(x20)  # noqa: E731
            theirs = lambda: mdp_flow([mdp.nodes.QuadraticExpansionNode(),  # noqa: E731
                                       mdp.nodes.SFANode(output_dim=8)], x20)
            sk = (lambda: make_pipeline(PolynomialFeatures(2, include_bias=False),  # noqa: E731
                                        SkSFA(n_components=8)).fit(x20)) if SkSFA else None
        t_ours, m_ours, t_mdp, m_mdp = paired_best(ours, theirs, repeats)
        e_ours, y_ours, e_mdp, y_mdp = paired_best(
            lambda: m_ours.transform(data),
            lambda: m_mdp.execute(data) if hasattr(m_mdp, "execute") else m_mdp(data), repeats)
        row = {"model": name, "train_ours": t_ours, "train_mdp": t_mdp, "exec_ours": e_ours,
               "exec_mdp": e_mdp, "min_corr": abscorr(y_ours, y_mdp).min(),
               "train_sk": np.nan, "exec_sk": np.nan, "corr_sk": np.nan}
        if sk is not None:
            try:
                t_sk, m_sk = best_time(sk, repeats)
                e_sk, y_sk = best_time(lambda: m_sk.transform(data), repeats)
                row.update(train_sk=t_sk, exec_sk=e_sk, corr_sk=abscorr(y_ours, y_sk).min())
            except Exception as exc:  # report, don't hide
                print(f"  sklearn-sfa failed on {name}: {type(exc).__name__}: {exc}")
        rows.append(row)
    return rows


def print_models(rows):
    print("\nSFA models on 2511 x 450 (times in ms, best of repeats; ratio = other / ours)")
    hdr = (f"{'model':24s} {'train ours':>10s} {'MDP':>8s} {'ratio':>6s} {'sk-sfa':>8s} {'ratio':>6s}"
           f" | {'exec ours':>9s} {'MDP':>7s} {'ratio':>6s} {'sk-sfa':>7s} | {'min|corr| MDP':>13s} {'sk':>7s}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        ms = lambda v: f"{1e3 * v:8.1f}" if np.isfinite(v) else f"{'-':>8s}"  # noqa: E731
        rt = lambda a, b: f"{a / b:6.2f}" if np.isfinite(a) else f"{'-':>6s}"  # noqa: E731
        print(f"{r['model']:24s} {1e3 * r['train_ours']:10.1f} {ms(r['train_mdp'])} "
              f"{rt(r['train_mdp'], r['train_ours'])} {ms(r['train_sk'])} "
              f"{rt(r['train_sk'], r['train_ours'])} | {1e3 * r['exec_ours']:9.2f} "
              f"{1e3 * r['exec_mdp']:7.2f} {rt(r['exec_mdp'], r['exec_ours'])} "
              f"{(1e3 * r['exec_sk']) if np.isfinite(r['exec_sk']) else float('nan'):7.2f} | "
              f"{r['min_corr']:13.6f} {r['corr_sk']:7.4f}")


def exact_floor(x, rows, repeats, k=20):
    """What exact float64 linear SFA (450 -> ``k``) cannot avoid, each part timed alone (best of
    ``repeats``) as our solver runs it: the passes over the data (mean, shifted copy, time
    derivative), the two covariance products (BLAS syrk, lower triangles), the Cholesky
    factor of the scaled covariance and the reduction of the derivative covariance to a standard
    eigenproblem (dpotrf, dsygst), the tridiagonal reduction and the k eigenpairs
    (:func:`sfaloc.sfa.solver.smallest_eigenpairs`). Their sum over MDP's training time is the
    most an exact float64 method can gain over MDP here; the same with float32 products instead,
    at float32 accuracy, for comparison."""
    import scipy.linalg
    from scipy.linalg.blas import dsyrk, ssyrk
    from sfaloc.sfa.solver import smallest_eigenpairs

    def passes():
        xc = x - x.mean(axis=0)
        return xc, xc[1:] - xc[:-1]

    t_pass, (xc, dx) = best_time(passes, repeats)
    t_prod, (c, cd) = best_time(lambda: (dsyrk(1.0 / len(xc), xc.T, lower=1),
                                         dsyrk(1.0 / len(dx), dx.T, lower=1)), repeats)
    sc = 1.0 / np.sqrt(np.diag(c))
    # Fortran order, as LAPACK reads them (the solver hands them over without copies too)
    a, ad = np.asfortranarray(c * np.outer(sc, sc)), np.asfortranarray(cd * np.outer(sc, sc))
    t_chol, (lo, _) = best_time(lambda: scipy.linalg.lapack.dpotrf(a, lower=1, clean=1), repeats)
    t_red, (m, _) = best_time(lambda: scipy.linalg.lapack.dsygst(ad, lo, itype=1, lower=1), repeats)
    t_eig, _ = best_time(lambda: smallest_eigenpairs(m.copy(order="F"), k), repeats)
    x32, dx32 = xc.astype(np.float32), dx.astype(np.float32)
    t_prod32, _ = best_time(lambda: (ssyrk(1.0, x32.T, lower=1), ssyrk(1.0, dx32.T, lower=1)), repeats)
    parts = {"passes_s": t_pass, "products_s": t_prod, "cholesky_s": t_chol, "reduction_s": t_red,
             "eigenpairs_s": t_eig}
    floor = sum(parts.values())
    mdp_s = rows[0]["train_mdp"]
    out = {**parts, "floor_s": floor, "products_float32_s": t_prod32, "mdp_linear_train_s": mdp_s,
           "ceiling_float64": mdp_s / floor, "ceiling_float32": mdp_s / (floor - t_prod + t_prod32),
           "k": k}
    print(f"\nexact float64 floor of linear SFA {x.shape[1]}->{k} on {x.shape[0]} x {x.shape[1]}: passes over "
          f"the data (mean, shift, derivative) {1e3 * t_pass:.1f} ms, the two covariance products "
          f"{1e3 * t_prod:.1f} ms, Cholesky {1e3 * t_chol:.1f} ms + reduction to a standard eigenproblem "
          f"{1e3 * t_red:.1f} ms, tridiagonal reduction + {k} eigenpairs {1e3 * t_eig:.1f} ms: "
          f"{1e3 * floor:.1f} ms = {100 * floor / mdp_s:.0f} % of MDP's training ({1e3 * mdp_s:.1f} ms), so an "
          f"exact float64 method is at most {out['ceiling_float64']:.2f}x MDP's speed here; with float32 "
          f"products ({1e3 * t_prod32:.1f} ms) at most {out['ceiling_float32']:.2f}x, at float32 accuracy")
    return out


def synthetic_panoramas(rng, n_cond=9, n_img=279, h=60, w=600):
    """Smooth grey panoramas along a closed loop: a wrapped world texture seen from a moving
    camera (horizontal shift + vertical parallax), with per-condition lighting changes."""
    from scipy.ndimage import gaussian_filter

    world = gaussian_filter(rng.standard_normal((h + 20, 3 * w)), (2, 4), mode="wrap")
    world = (world - world.min()) / np.ptp(world)
    ang = np.linspace(0, 2 * np.pi, n_img, endpoint=False)
    cols = ((np.sin(ang) + 1) * w * 0.9).astype(int)
    rows = ((np.cos(ang) + 1) * 9.5).astype(int)
    out = np.empty((n_img * n_cond, h, w), dtype=np.uint8)
    k = 0
    for i in range(n_img):  # position-major, as the reordered training sequence
        view = world[rows[i] : rows[i] + h, cols[i] : cols[i] + w]
        for c in range(n_cond):
            gain, bias = 0.6 + 0.4 * rng.random(), 0.2 * rng.random()
            out[k] = np.clip(255 * (gain * view + bias), 0, 255).astype(np.uint8)
            k += 1
    return out


def bench_hierarchy(rng, n_cond, n_img, n_rotations):
    from sfaloc.sfa.hierarchy import HierarchicalSFA, HierarchyConfig

    pan = synthetic_panoramas(rng, n_cond, n_img)
    cfg = HierarchyConfig(n_rotations=n_rotations)
    print(f"\nHierarchical network on {n_cond} x {n_img} = {len(pan)} panoramas 60 x 600 "
          f"(n_rotations={n_rotations}), grids {cfg.grids()}")
    t = time.perf_counter()
    h = HierarchicalSFA(cfg, seed=0, verbose=True).fit(pan)
    t_train = time.perf_counter() - t
    t = time.perf_counter()
    y = h.transform(pan)
    t_exec = time.perf_counter() - t
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2  # KiB -> GiB
    print(f"training {t_train:.1f} s (goal < 600 s); execution {1e3 * t_exec / len(pan):.2f} ms "
          f"per frame ({len(pan)} frames in {t_exec:.1f} s); peak RSS {rss:.2f} GiB (goal < 4)")
    print(f"output shape {y.shape}, Delta of the 8 outputs: {np.round(h.delta_, 4)}")
    return {"n_panoramas": len(pan), "n_rotations": n_rotations, "train_s": t_train,
            "exec_ms_per_frame": 1e3 * t_exec / len(pan), "peak_rss_gib": rss}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--quick", action="store_true", help="hierarchy on 2 x 279 frames only")
    ap.add_argument("--no-hierarchy", action="store_true")
    ap.add_argument("--n-rotations", type=int, default=1)
    ap.add_argument("--json", help="also write the figures to this JSON file (make bench: build/bench/sfa.json)")
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"numpy {np.__version__}, MDP {mdp.__version__}, python {sys.version.split()[0]}")
    if SkSFA is None:
        print("NOTE: sklearn-sfa is not installed, its columns are skipped. Install with\n"
              "  .venv/bin/pip install -c requirements.lock -r benchmarks/requirements-bench.txt")
    else:
        import sksfa  # noqa: F401
        print("sklearn-sfa installed (0.1.6 pinned in benchmarks/requirements-bench.txt)")
    x = paper_data(rng)
    rows = bench_models(x, a.repeats)
    print_models(rows)
    result = {"date": time.strftime("%Y-%m-%d"), "shape": list(x.shape), "models": rows,
              "floor": exact_floor(x, rows, a.repeats), "sklearn_sfa": SkSFA is not None}
    if not a.no_hierarchy:
        result["hierarchy"] = bench_hierarchy(rng, 2 if a.quick else 9, 279, a.n_rotations)
    if a.json:
        atomic.write_json(a.json, json.loads(json.dumps(result, default=float)))
        print(f"results -> {a.json}")


if __name__ == "__main__":
    main()
