"""Benchmark of the GLS solvers (not a test): ``python bench/bench.py [--quick]``.

For the paper's path (n ~ 700) and the rectangle repeated (n ~ 7 000, 70 000, 700 000), and
for each solver where feasible, it measures

* assembly time (banded: ``banded_system``; sparse: ``assemble``),
* factor + solve time (the rest of ``solve_banded`` / ``solve_sparse``),
* total, and the fast/sparse ratio of totals measured in the same run,
* peak memory: ``ru_maxrss`` of a fresh child process per case (so it includes the Python
  interpreter with numpy/scipy loaded, about 60-90 MB, and the problem data),
* the same problem solved the way a user would otherwise do it: a QP in CVXPY + Clarabel
  (same model, cost and grid: the discrete cost ``dt/2 sum |C x - xi|^2 + sum_j mu_j^2 dt/2
  sum |D_j u|^2`` subject to the collocation rows of the dynamics and the rest-to-rest
  conditions), timed end to end (problem construction + compile + solve) and solver-only;
  the objective of the GLS solution under that cost is reported beside the QP optimum.

plus the n = 40 000 memory case, n = 1 000 000 end to end (``gltrack.gls.solve``: path,
assembly, solve and the residual check of ``unpack``, in a fresh process), and the
whole-process time of ``gltrack compile specs/paper-crane.yaml`` where a ``gltrack``
command exists.  Times are medians of several repeats for small n, single runs for large
n.  The table is printed and written to ``out/bench.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WAYPOINTS = [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
SPEEDS = [0.25, 0.2, 0.25, 0.2]


# --------------------------------------------------------------------------- child side
def make_problem(repeat: int):
    from gltrack.core.model import crane2d
    from gltrack.core.reference import sample_path
    from gltrack.gls.problem import TrackingProblem

    wp = [WAYPOINTS[0]] + [p for _ in range(repeat) for p in WAYPOINTS[1:]]
    ref = sample_path(wp, SPEEDS * repeat, (1.5, 1.5), 0.01)
    return TrackingProblem(crane2d(1.316, 0.419), ref, (0.5e-3, 0.5e-3))


def discrete_cost(problem, x, u):
    """The discrete objective both formulations are scored with."""
    import numpy as np

    from gltrack.core.diffmat import differentiation_matrix

    ref = problem.reference
    dt = ref.dt
    e = x @ problem.model.C.T - ref.xi
    J = 0.5 * dt * float(np.sum(e * e))
    for j, mu in enumerate(problem.mus, start=1):
        Dj = differentiation_matrix(ref.n, dt, problem.support, j)
        J += 0.5 * mu**2 * dt * float(np.sum((Dj @ u) ** 2))
    return J


def child_gls(solver: str, repeat: int, reps: int) -> dict:
    import numpy as np

    from gltrack.gls import banded
    from gltrack.gls.sparse import assemble, solve_sparse

    problem = make_problem(repeat)
    n = problem.reference.n
    p, q = problem.model.p, problem.model.q
    t_asm, t_tot = [], []
    for _ in range(reps):
        if solver == "parts":  # what a compile runs: gltrack.gls.driver.solve, one axis at a time,
            from gltrack.constants import SOLVE_THREADS  # with the compiler's solve threads
            from gltrack.gls.driver import solve
            from gltrack.gls.threads import set_threads

            set_threads(SOLVE_THREADS)

            t0 = time.perf_counter()
            sol = solve(problem)
            t2 = time.perf_counter()
            t_asm.append(0.0)
            t_tot.append(t2 - t0)
            continue
        if solver == "banded":
            t0 = time.perf_counter()
            sysm = banded.banded_system(problem)
            t1 = time.perf_counter()
            z, info = banded.solve_banded_system(sysm)
            t2 = time.perf_counter()
            del sysm
        else:
            t0 = time.perf_counter()
            assemble(problem)
            t1 = time.perf_counter()
            z, info = solve_sparse(problem)  # total: solve_sparse alone (it assembles inside)
            t2 = time.perf_counter()
            t_asm.append(t1 - t0)
            t_tot.append(t2 - t1)
            continue
        t_asm.append(t1 - t0)
        t_tot.append(t2 - t0)
    Z = np.hstack([sol.x, sol.lam, sol.u]) if solver == "parts" else z.reshape(n, 2 * p + q)
    info = sol.residuals if solver == "parts" else info
    out = {
        "n": n,
        "assembly_s": float(np.median(t_asm)),
        "total_s": float(np.median(t_tot)),
        "repeats": reps,
        "objective": discrete_cost(problem, Z[:, :p], Z[:, 2 * p:]),
        "info": {k: float(v) for k, v in info.items()},
    }
    out["factor_solve_s"] = out["total_s"] - out["assembly_s"]
    np.save(os.environ["BENCH_Z"], Z[:, 2 * p:]) if os.environ.get("BENCH_Z") else None
    return out


def child_cvxpy(repeat: int, reps: int) -> dict:
    import cvxpy as cp
    import numpy as np

    from gltrack.core.diffmat import differentiation_matrix
    from gltrack.core.model import rest_state
    from gltrack.gls.discretise import input_equation_coeffs, kink_corrections

    problem = make_problem(repeat)
    ref, model = problem.reference, problem.model
    n, dt = ref.n, ref.dt
    A, B, C = model.A, model.B, model.C
    p, q = model.p, model.q
    m = problem.m
    t_tot, t_solver = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        D = [None] + [differentiation_matrix(n, dt, problem.support, k) for k in range(1, m + 1)]
        kink = kink_corrections(problem, None, input_equation_coeffs(problem.mus))[:, :p]
        x0, u0 = rest_state(model, ref.xi[0])
        xf, uf = rest_state(model, ref.xi[-1])
        X = cp.Variable((n, p))
        U = cp.Variable((n, q))
        cost = 0.5 * dt * cp.sum_squares(X @ C.T - ref.xi)
        for j, mu in enumerate(problem.mus, start=1):
            cost += 0.5 * mu**2 * dt * cp.sum_squares(D[j] @ U)
        # the same collocation rows as the GLS system (kink-corrected), rest to rest
        dyn = D[1] @ X - X @ A.T - U @ B.T
        cons = [dyn[1:n - 1] == kink[1:n - 1], X[0] == x0, X[n - 1] == xf, U[0] == u0, U[n - 1] == uf]
        for k in range(1, m + 1):
            DU = D[k] @ U
            cons += [DU[0] == 0, DU[n - 1] == 0]
        prob = cp.Problem(cp.Minimize(cost), cons)
        # Clarabel's default gaps (1e-8 absolute) stop ~5e-5 short of the optimum of this
        # small objective (~1e-5): tightened so the objectives can be compared
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-14, tol_gap_rel=1e-12, tol_feas=1e-12)
        t1 = time.perf_counter()
        t_tot.append(t1 - t0)
        t_solver.append(prob.solver_stats.solve_time or float("nan"))
    return {
        "n": n,
        "total_s": float(np.median(t_tot)),
        "solver_s": float(np.median(t_solver)),
        "repeats": reps,
        "status": prob.status,
        "objective": float(prob.value),
        "objective_check": discrete_cost(problem, X.value, U.value),
    }


def child_end_to_end(repeat: int) -> dict:
    t0 = time.perf_counter()
    from gltrack.gls.driver import solve

    problem = make_problem(repeat)
    t1 = time.perf_counter()
    sol = solve(problem, "banded")
    t2 = time.perf_counter()
    return {"n": problem.reference.n, "path_s": t1 - t0, "solve_unpack_s": t2 - t1,
            "total_s": t2 - t0, "residuals": sol.residuals}


def child_generic(repeat: int) -> dict:
    """The GLS system solved the generic way: ``L`` and the constraints assembled with
    scipy.sparse (:func:`gltrack.gls.sparse.assemble`), then one ``spsolve`` (SuperLU) of the
    augmented KKT system of ``min |G z - h|^2  s.t.  E z = e``::

        [ I   G   0  ] [r]   [h]
        [ G^T 0   E^T] [z] = [0]
        [ 0   E   0  ] [v]   [e]
    """
    import numpy as np
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from gltrack.gls import banded
    from gltrack.gls.sparse import assemble

    problem = make_problem(repeat)
    t0 = time.perf_counter()
    sysm = assemble(problem)
    G = (sysm.G @ sp.diags(sysm.col_scale)).tocsr()
    E = (sysm.E @ sp.diags(sysm.col_scale)).tocsr()
    mg, nz = G.shape
    K = sp.bmat([[sp.identity(mg), G, None], [G.T, None, E.T], [None, E, None]], format="csc")
    rhs = np.concatenate([sysm.h, np.zeros(nz), sysm.e])
    t1 = time.perf_counter()
    sol = spla.spsolve(K, rhs)
    t2 = time.perf_counter()
    z = sysm.col_scale * sol[mg:mg + nz]
    zb, _ = banded.solve_banded(problem)
    return {"n": problem.reference.n, "assembly_s": t1 - t0, "spsolve_s": t2 - t1, "total_s": t2 - t0,
            "kkt_size": int(K.shape[0]), "kkt_nnz": int(K.nnz),
            "max_rel_diff_to_banded": float(np.abs(z - zb).max() / np.abs(zb).max())}


def child_main(argv):
    kind = argv[0]
    if kind == "generic":
        res = child_generic(int(argv[1]))
    elif kind == "gls":
        res = child_gls(argv[1], int(argv[2]), int(argv[3]))
    elif kind == "cvxpy":
        res = child_cvxpy(int(argv[1]), int(argv[2]))
    else:
        res = child_end_to_end(int(argv[1]))
    res["maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print("BENCH_JSON " + json.dumps(res))


# --------------------------------------------------------------------------- parent side
def run_child(args, timeout):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, __file__, "--child", *map(str, args)], env=env,
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {timeout} s"}
    wall = time.perf_counter() - t0
    for line in proc.stdout.splitlines():
        if line.startswith("BENCH_JSON "):
            res = json.loads(line[len("BENCH_JSON "):])
            res["process_s"] = wall
            return res
    tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
    return {"error": " | ".join(tail) or f"exit {proc.returncode}"}


def compile_time():
    exe = shutil.which("gltrack") or (str(ROOT / ".venv/bin/gltrack") if (ROOT / ".venv/bin/gltrack").exists() else None)
    spec = ROOT / "specs" / "paper-crane.yaml"
    if exe is None or not spec.exists():
        return {"skipped": "no gltrack command or no specs/paper-crane.yaml in this checkout"}
    times = []
    for _ in range(3):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            proc = subprocess.run([exe, "compile", str(spec), "--out", tmp, "--quiet"],
                                  capture_output=True, text=True, cwd=ROOT)
            times.append(time.perf_counter() - t0)
        if proc.returncode not in (0, 1):
            return {"error": proc.stderr.strip()[-300:], "returncode": proc.returncode}
    times.sort()
    return {"command": f"{exe} compile specs/paper-crane.yaml --out <tmp> --quiet",
            "median_s": times[1], "all_s": times}


def _timed(cmd, env=None, cwd=ROOT) -> tuple[float, float, int]:
    """Wall time, peak RSS (MB, ``ru_maxrss`` of the child from ``wait4``) and exit status."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=cwd)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.stderr.close()
    return wall, ru.ru_maxrss / 1024, os.waitstatus_to_exitcode(status)


def compile_bytecode(tree: Path) -> None:
    """Write the bytecode of ``tree``'s package before timing it, as an installed or once-run
    package has it: where ``PYTHONDONTWRITEBYTECODE`` is set, a module edited since its
    ``.pyc`` was written is compiled again by every process (banded.py alone: ~30 ms)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(Path(tree) / "gltrack")], env=env, check=False,
                   stdout=subprocess.DEVNULL)


def whole_process(quick: bool) -> dict:
    """``gltrack compile`` of the long specs (bench/long_spec.py) as a user runs it, a fresh
    process each, beside ``python -c "import numpy, scipy.linalg, yaml"`` and the generic
    sparse solve of the same GLS system, all in this run.  The compile children get the
    environment without ``OPENBLAS_NUM_THREADS``: the compiler sets its BLAS threads itself."""
    sys.path.insert(0, str(ROOT / "bench"))
    from long_spec import spec

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    compile_bytecode(ROOT)
    base_cmd = [sys.executable, "-c", "import numpy, scipy.linalg, yaml"]
    out: dict = {"baseline_command": " ".join(base_cmd[1:]), "cases": []}
    loops = [(1, 7), (100, 3)] + ([] if quick else [(2490, 1)])
    with tempfile.TemporaryDirectory() as tmp:
        base = []
        for lp, reps in loops:
            path = Path(tmp) / f"long-{lp}.yaml"
            path.write_text(spec(lp))
            cmd = [sys.executable, "-m", "gltrack", "compile", str(path), "--out", str(Path(tmp) / "out"), "--quiet"]
            times, peaks = [], []
            for _ in range(reps):
                if lp == 1:  # the baseline, interleaved with the case it is compared to
                    base.append(_timed(base_cmd, env)[0])
                wall, peak, rc = _timed(cmd, env)
                if rc not in (0, 1):
                    times = None
                    break
                times.append(wall)
                peaks.append(peak)
            row = {"loops": lp, "repeats": reps}
            if times is None:
                row["error"] = f"exit {rc}"
            else:
                row.update(median_s=float(sorted(times)[len(times) // 2]), all_s=times, peak_mb=max(peaks))
            out["cases"].append(row)
            print(f"  whole process, {lp} loops: done", file=sys.stderr, flush=True)
        out["baseline_median_s"] = float(sorted(base)[len(base) // 2])
        out["baseline_all_s"] = base
    out["generic_40k"] = run_child(["generic", 100], 1800)
    return out


def fmt(v, unit=""):
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if unit == "ms":
        return f"{v * 1e3:9.2f}"
    if unit == "s":
        return f"{v:9.3f}"
    return f"{v:9.1f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="n ~ 700 and 7 000 only, fewer repeats")
    ap.add_argument("--no-cvxpy", action="store_true")
    ap.add_argument("--cvxpy-all", action="store_true",
                    help="also run CVXPY at n ~ 700 000 (minutes and several GB)")
    ap.add_argument("--out", default=str(ROOT / "out" / "bench.json"))
    args = ap.parse_args()

    # (label, repeats of the rectangle, median over, sparse?, cvxpy?)
    cases = [("700", 1, 15, True, True), ("7k", 17, 7, True, True)]
    if not args.quick:
        cases += [("40k", 100, 3, True, True), ("70k", 173, 3, True, True),
                  ("700k", 1736, 1, False, args.cvxpy_all)]
    results = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                           "loadavg_start": os.getloadavg(), "platform": platform.platform()},
               "memory_note": "peak memory = ru_maxrss of a fresh child process per case "
                              "(interpreter + numpy/scipy + problem + solver)",
               "cases": []}
    try:
        import clarabel
        import cvxpy
        results["machine"]["cvxpy"] = cvxpy.__version__
        results["machine"]["clarabel"] = clarabel.__version__
        have_cvx = not args.no_cvxpy
    except ImportError:
        have_cvx = False
        results["machine"]["cvxpy"] = "not installed (pip install cvxpy clarabel)"
    for label, rep, reps, do_sparse, do_cvx in cases:
        row = {"case": label, "repeat": rep}
        row["banded"] = run_child(["gls", "banded", rep, reps], 900)
        row["parts"] = run_child(["gls", "parts", rep, reps], 900)
        if do_sparse:
            row["sparse"] = run_child(["gls", "sparse", rep, max(1, reps // 2) if rep > 50 else reps], 900)
        if do_cvx and have_cvx:
            row["cvxpy"] = run_child(["cvxpy", rep, 3 if rep <= 17 else 1], 900)
        b, s, c = row["banded"], row.get("sparse", {}), row.get("cvxpy", {})
        if "total_s" in b and "total_s" in s:
            row["sparse_over_banded"] = s["total_s"] / b["total_s"]
        if "total_s" in b and "total_s" in c:
            row["cvxpy_over_banded"] = c["total_s"] / b["total_s"]
            row["cvxpy_solver_only_over_banded"] = c["solver_s"] / b["total_s"]
            row["objective_rel_gap"] = (b["objective"] - c["objective"]) / abs(c["objective"])
        results["cases"].append(row)
        print(f"  {label}: done", file=sys.stderr, flush=True)
    if not args.quick:
        results["end_to_end_1e6"] = run_child(["e2e", 2481], 900)
    results["whole_process"] = whole_process(args.quick)
    results["compile_paper_crane"] = compile_time()
    results["machine"]["loadavg_end"] = os.getloadavg()

    # ---- table
    hdr = (f"{'case':>5} {'n':>8} {'solver':>7} {'asm ms':>9} {'fac+sol ms':>10} {'total ms':>9} "
           f"{'peak MB':>8} {'ratio':>7}  objective")
    print(hdr)
    print("-" * len(hdr))
    for row in results["cases"]:
        for name in ("banded", "parts", "sparse", "cvxpy"):
            r = row.get(name)
            if r is None:
                continue
            if "error" in r:
                print(f"{row['case']:>5} {'':>8} {name:>7}  {r['error']}")
                continue
            ratio = ""
            if name == "parts" and "total_s" in r and "total_s" in row["banded"]:
                ratio = f"{row['banded']['total_s'] / r['total_s']:7.1f}x"
            if name == "sparse" and "sparse_over_banded" in row:
                ratio = f"{row['sparse_over_banded']:7.1f}x"
            if name == "cvxpy":
                ratio = f"{row['cvxpy_over_banded']:7.1f}x"
            asm = fmt(r.get("assembly_s"), "ms") if name not in ("cvxpy", "parts") else f"{'':>9}"
            fs = fmt(r.get("factor_solve_s"), "ms") if name != "cvxpy" else fmt(r.get("solver_s"), "ms") + "*"
            print(f"{row['case']:>5} {r['n']:>8} {name:>7} {asm} {fs:>10} {fmt(r['total_s'], 'ms')} "
                  f"{r['maxrss_mb']:8.0f} {ratio:>8}  {r['objective']:.9e}")
        if "objective_rel_gap" in row:
            print(f"{'':>5} {'':>8} {'':>7} objective (GLS - QP)/QP = {row['objective_rel_gap']:+.2e}")
    print("ratio: slower solver's total over banded total, same run (parts: banded total over parts "
          "total).  parts: gltrack.gls.driver.solve, the axes solved one at a time (two threads from "
          "40 960 unknowns, as a compile), residual checks "
          "included.  * cvxpy: Clarabel solve time only; its total includes building and compiling the problem.")
    e = results.get("end_to_end_1e6")
    if e:
        if "error" in e:
            print(f"n=1e6 end to end: {e['error']}")
        else:
            print(f"n={e['n']} end to end (path + assemble + solve + unpack residuals, fresh "
                  f"process): {e['total_s']:.1f} s in-process, {e['process_s']:.1f} s whole "
                  f"process, peak {e['maxrss_mb']:.0f} MB")
    wp = results["whole_process"]
    print("\nwhole process: gltrack compile of bench/long_spec.py LOOPS (fresh process, median; "
          "peak = ru_maxrss of the child)")
    print(f"  baseline  {wp['baseline_command']}: {wp['baseline_median_s'] * 1e3:.0f} ms")
    gen = wp.get("generic_40k", {})
    rows = {c["loops"]: c for c in wp["cases"]}
    for c in wp["cases"]:
        if "error" in c:
            print(f"  {c['loops']:>5} loops: {c['error']}")
            continue
        n = {1: 703, 100: 40426, 2490: 1001007}.get(c["loops"], "?")
        extra = ""
        if c["loops"] == 1:
            extra = f"  {c['median_s'] / wp['baseline_median_s']:.2f}x the import baseline (target <= 1.5x)"
        if c["loops"] == 100 and "total_s" in gen:
            extra = (f"  generic sparse solve {gen['total_s']:.2f} s (assembly {gen['assembly_s']:.2f} + "
                     f"spsolve {gen['spsolve_s']:.2f}): {gen['total_s'] / c['median_s']:.1f}x slower (target >= 8x)")
        if c["loops"] == 2490 and "median_s" in rows.get(100, {}):
            extra = f"  {c['median_s'] / rows[100]['median_s']:.1f}x the 40k time (target <= 30x, <= 15 s, <= 1.5 GB)"
        print(f"  n = {n:>9}: {c['median_s']:7.2f} s  peak {c['peak_mb']:6.0f} MB{extra}")
    if "error" in gen:
        print(f"  generic sparse solve: {gen['error']}")
    cc = results["compile_paper_crane"]
    print("gltrack compile specs/paper-crane.yaml:",
          f"{cc['median_s'] * 1e3:.0f} ms whole process (median of 3)" if "median_s" in cc else cc)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(f"written {out}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child_main(sys.argv[2:])
    else:
        main()
