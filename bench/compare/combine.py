#!/usr/bin/env python3
"""Print the comparison table (markdown) from the two sides' JSON files.

    combine.py CROCODDYL_JSON[,CROCODDYL_JSON...] [TOMPC_JSON[,TOMPC_JSON...]]

If TOMPC_JSON is absent or missing, only the Crocoddyl figures are printed, and it says so.
Ratios are tompc / Crocoddyl (below 1 means tompc is faster).

With several files per side (run.sh's ROUNDS, the sides run alternately), the first table is
of the first round, and a second table gives, per round, the ratio of the mean times per
iteration, and over all rounds the ratio of the fastest solves (each side's fastest solve,
divided by its iterations): on a machine whose load comes and goes, the minimum is the figure
least moved by the other tenants, and both sides are measured the same way.
"""
import json
import os
import sys


def load(path):
    if path and os.path.isfile(path):
        with open(path) as fh:
            obj = json.load(fh)
        return {r["T"]: r for r in obj["results"]}, obj
    return None, None


def fmt(x, spec):
    return "-" if x is None else format(x, spec)


def rounds(arg):
    """The per-T results of each file of a comma-separated list (missing files skipped)."""
    return [r for r, _ in (load(p) for p in (arg or "").split(",") if p) if r is not None]


def print_rounds(crocs, rusts):
    """Per round the mean-time ratio; over all rounds the fastest-solve ratio."""
    n = min(len(crocs), len(rusts))
    print()
    print(f"{n} rounds, the sides alternating. Per FDDP iteration, tompc / Crocoddyl: the ratio of "
          "the mean times in each round, and the ratio of the fastest solves over all rounds "
          "(ms per iteration, Crocoddyl / tompc):")
    print()
    print("| T | " + " | ".join(f"round {i + 1} (means)" for i in range(n)) + " | fastest solves | ratio |")
    print("|---|" + "---|" * n + "---|---|")
    for T in sorted(crocs[0]):
        means = []
        for c, r in zip(crocs[:n], rusts[:n]):
            if T in r:
                means.append(f"{r[T]['mean_time_per_iteration_ms'] / c[T]['mean_time_per_iteration_ms']:.2f}")
            else:
                means.append("-")
        fc = min(c[T]["min_time_per_iteration_ms"] for c in crocs[:n])
        fr = [r[T]["min_time_per_iteration_ms"] for r in rusts[:n] if T in r]
        best = f"{fc:.3f} / {min(fr):.3f} | {min(fr) / fc:.2f}" if fr else f"{fc:.3f} / - | -"
        print(f"| {T} | " + " | ".join(means) + f" | {best} |")


def main():
    crocs = rounds(sys.argv[1])
    rusts = rounds(sys.argv[2] if len(sys.argv) > 2 else None)
    first_croc = sys.argv[1].split(",")[0]
    first_rust = (sys.argv[2] if len(sys.argv) > 2 else "").split(",")[0] or None
    croc, croc_all = load(first_croc)
    rust, _ = load(first_rust)
    m = croc_all["machine"]
    print(f"Date {croc_all['date_utc']}; {m['cpu']}, nproc {m['nproc']}; pinocchio {m['pinocchio']}, "
          f"crocoddyl {m['crocoddyl']}; load average {m['loadavg'][0]:.2f} at start")
    print()
    if rust is None:
        print("tompc side missing: Crocoddyl figures only.")
        print()
        print("| T | iterations | final cost | ms / iteration: wall mean; wall min; CPU mean "
              "| calc+calcDiff ms: wall mean; wall min; CPU mean |")
        print("|---|---|---|---|---|")
        for T, c in sorted(croc.items()):
            print(f"| {T} | {c['iterations']} | {c['final_cost']!r} | {c['mean_time_per_iteration_ms']:.3f}; "
                  f"{c['min_time_per_iteration_ms']:.3f}; {fmt(c.get('cpu_time_per_iteration_ms'), '.3f')} "
                  f"| {c['calc_calcdiff_ms']:.3f}; {c['calc_calcdiff_min_ms']:.3f}; "
                  f"{fmt(c.get('calc_calcdiff_cpu_ms'), '.3f')} |")
        return
    print("Times are wall-clock means; CPU-time ratios (process CPU time, robust to other load) follow "
          "when both sides report them.")
    print()
    print("| T | iters croc / tompc | final cost croc | final cost tompc | rel. diff | ms/iter croc | ms/iter tompc "
          "| ratio | CPU ratio | calc+diff ms croc | calc+diff ms tompc | ratio | CPU ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for T, c in sorted(croc.items()):
        r = rust.get(T, {})
        fc, ft = c["final_cost"], r.get("final_cost")
        rel = None if ft is None else abs(ft - fc) / abs(fc)
        ti, tr = c["mean_time_per_iteration_ms"], r.get("mean_time_per_iteration_ms")
        ei, er = c["calc_calcdiff_ms"], r.get("calc_calcdiff_ms")
        ci, cr = c.get("cpu_time_per_iteration_ms"), r.get("cpu_time_per_iteration_ms")
        cei, cer = c.get("calc_calcdiff_cpu_ms"), r.get("calc_calcdiff_cpu_ms")
        cpu_it = None if ci is None or cr is None else cr / ci
        cpu_ev = None if cei is None or cer is None else cer / cei
        print(f"| {T} | {c['iterations']} / {r.get('iterations', '-')} | {fc!r} | {'-' if ft is None else repr(ft)} "
              f"| {fmt(rel, '.2e')} | {ti:.3f} | {fmt(tr, '.3f')} | {fmt(None if tr is None else tr / ti, '.2f')} "
              f"| {fmt(cpu_it, '.2f')} | {ei:.3f} | {fmt(er, '.3f')} | {fmt(None if er is None else er / ei, '.2f')} "
              f"| {fmt(cpu_ev, '.2f')} |")
    par = {T: r["parallel"] for T, r in sorted(rust.items()) if "parallel" in r}
    if par:
        print()
        print("tompc, knots evaluated in parallel (rayon, `Problem::set_parallel(true)`) vs sequential, wall clock:")
        print()
        print("| T | threads | ms/iter seq | ms/iter par | speed-up (mean; min/min) "
              "| calc+diff ms seq | calc+diff ms par | speed-up (mean; min/min) |")
        print("|---|---|---|---|---|---|---|---|")
        for T, p in par.items():
            r = rust[T]
            print(f"| {T} | {p['threads']} | {r['mean_time_per_iteration_ms']:.3f} | {p['mean_time_per_iteration_ms']:.3f} "
                  f"| {p['speedup_per_iteration']:.2f}; {p['speedup_per_iteration_min']:.2f} "
                  f"| {r['calc_calcdiff_ms']:.3f} | {p['calc_calcdiff_ms']:.3f} "
                  f"| {p['speedup_calc_calcdiff']:.2f}; {p['speedup_calc_calcdiff_min']:.2f} |")
    if len(crocs) > 1 and rusts:
        print_rounds(crocs, rusts)


if __name__ == "__main__":
    main()
