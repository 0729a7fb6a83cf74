#!/usr/bin/env python3
"""The figure of RESULTS.md "What a faster MPC buys": tracking error and minimum distance of
the `mpc-rate` scenario's runs against the MPC period, with and without latency compensation.

    cargo run --release -- scenario mpc-rate            # writes out/mpc-rate/summary.json
    target/mujoco-venv/bin/python bench/realtime/plot_mpc_rate.py out/mpc-rate/summary.json docs/figures/mpc-rate.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker


def main(summary, out):
    rows = json.load(open(summary))
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for comp, style in ((True, "o-"), (False, "s--")):
        sel = sorted((r for r in rows if r["latency_compensation"] == comp), key=lambda r: r["mpc_period_s"])
        ms = [1e3 * r["mpc_period_s"] for r in sel]
        label = "latency compensation" if comp else "measured state"
        a.plot(ms, [1e3 * r["position_error_mean_m"] for r in sel], style, label=f"mean, {label}")
        a.plot(ms, [1e3 * r["final_position_error_m"] for r in sel], style, alpha=0.5, label=f"final, {label}")
        b.plot(ms, [1e3 * r["min_distance_m"] for r in sel], style, label=label)
    d_th1 = 20.0
    b.axhline(d_th1, color="r", ls=":", label="d_th1")
    a.set(xlabel="MPC period [ms]", ylabel="tool position error [mm]", xscale="log", title="tracking")
    b.set(xlabel="MPC period [ms]", ylabel="minimum distance on the plant [mm]", xscale="log", title="clearance")
    for ax in (a, b):
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set_xticks([5, 10, 20, 50], ["5", "10", "20", "50"])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Scenario 1 on a plant with armature 0.3, damping 2, torque noise 0.5 N·m (unknown to the MPC)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(*sys.argv[1:3])
