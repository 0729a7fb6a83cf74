#!/usr/bin/env python3
"""Drive `tompc control --realtime` with a MuJoCo plant paced at 1 kHz of wall-clock time.

mujoco_plant.py runs in lock-step: the plant waits for every reply, so a slow MPC call only
slows the simulation down. A torque-controlled arm's driver does not wait: it wants a torque
every 1 ms and holds the previous one when the answer is late (a *missed cycle*). This plant
does the same. Step k is sent at start + k * dt of real time, its reply must come within the
reply budget (default 300 us) after sending, otherwise the previous torque is held for that
step and the reply, when it comes, is dropped as stale. Distances are measured on MuJoCo's
state afterwards, from the logged joint positions, so that work costs nothing in the loop.
Usage: see README.md in this folder.
"""
import argparse, gc, json, math, os, select, signal, subprocess, sys, time
from collections import deque
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np

from mujoco_plant import REFERENCE_MJCF, REPO, URDF, Urdf, build_plant, frame_error, mj_name

SPIN_S = 200e-6      # sleep until this long before a step's start, then spin on perf_counter
DRAIN_S = 60.0       # after the run: how long to wait for the late replies and the summary line


class LineReader:
    """Complete lines from a pipe without ever blocking past a deadline.

    readline() on a text-mode pipe blocks until a whole line is there, timeout or not, so the
    fd is made non-blocking and we keep our own buffer; select() waits with microsecond
    resolution (poll/epoll would round the 300 us budget up to a whole millisecond)."""

    def __init__(self, fd):
        os.set_blocking(fd, False)
        self.fd, self.buf, self.lines, self.eof = fd, b"", deque(), False

    def _fill(self):
        try:
            chunk = os.read(self.fd, 1 << 16)
        except BlockingIOError:
            return
        if not chunk:
            self.eof = True
            return
        *done, self.buf = (self.buf + chunk).split(b"\n")
        self.lines.extend(done)

    def next_line(self, deadline, spin=False):
        """The next line (bytes), or None if none is complete by `deadline` (perf_counter
        seconds, None = wait for ever) or the child closed its output. `spin` polls the pipe
        instead of sleeping in select(): a virtual CPU that halts while the plant waits can
        take hundreds of microseconds to be woken by the reply (measured here: about once a
        second), which a 300 us budget cannot absorb; a robot driver waits the same way."""
        while not self.lines:
            if self.eof:
                return None
            wait = None if deadline is None else deadline - time.perf_counter()
            if wait is not None and wait <= 0:
                return None
            if spin and wait is not None:
                self._fill()
            elif select.select([self.fd], [], [], wait)[0]:
                self._fill()
        return self.lines.popleft()


def set_rt_priority(priority):
    """SCHED_FIFO for the plant, as a robot driver runs. RESET_ON_FORK so the controller and the
    busy child we start later begin as ordinary processes (the controller sets its own)."""
    if priority <= 0:
        return "not requested"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
        return f"SCHED_FIFO {priority}"
    except (PermissionError, OSError) as e:
        print(f"warning: plant priority SCHED_FIFO {priority} refused ({e}); running as an ordinary process", file=sys.stderr)
        return f"refused ({e.strerror or e})"


def controller_command(args, run_index, period):
    """The `tompc control` command line for one run; --no-realtime-flag leaves out the flags an
    older binary rejects (it then runs lock-step inside each tick: every MPC call blocks)."""
    cmd = [args.tompc, "control", "--scenario", args.scenario, "--run", str(run_index), "--summary"]
    if not args.no_realtime_flag:
        cmd.append("--realtime")
        if period is not None:
            cmd += ["--mpc-period", str(period)]
        if args.controller_rt_priority > 0:
            cmd += ["--rt-priority", str(args.controller_rt_priority)]
    return cmd


class Plant:
    """MuJoCo's Panda built as mujoco_plant.py builds it, plus the addresses this loop needs."""

    def __init__(self, args, hello, urdf):
        self.model, self.robot = build_plant(args.mjcf, hello, urdf)
        if (ferr := frame_error(self.model, urdf, hello)) > 1e-6:
            sys.exit(f"MuJoCo body frames differ from the URDF link frames by {ferr:.2e}: the distances would be wrong")
        self.frame_error, self.hello = ferr, hello
        self.data = mujoco.MjData(self.model)
        jn = {self.model.joint(i).name for i in range(self.model.njnt)}
        joints = [self.model.joint(mj_name(j, jn)) for j in hello["joints"]]
        self.qadr, self.vadr = [j.qposadr[0] for j in joints], [j.dofadr[0] for j in joints]
        self.data.qpos[self.qadr], self.data.qvel[self.vadr] = hello["q0"], hello["v0"]
        self.obstacles = [self.model.geom(f"obstacle:{o['name']}").id for o in hello["obstacles"]]
        self.mocap = [self.model.body_mocapid[self.model.geom_bodyid[o]] for o in self.obstacles]
        self.pairs = [(self.model.geom(g).id, o) for g in self.robot for o in self.obstacles]

    def state_line(self, t):
        return (json.dumps({"t": t, "q": self.data.qpos[self.qadr].tolist(),
                            "v": self.data.qvel[self.vadr].tolist()}) + "\n").encode()

    def step(self, t, tau):
        """Obstacles to their place at t (mocap, as mujoco_plant.py), the torque, one mj_step."""
        for m, ob in zip(self.mocap, self.hello["obstacles"]):
            self.data.mocap_pos[m] = np.add(ob["position"], np.multiply(ob["velocity"], t))
        self.data.qfrc_applied[self.vadr] = tau
        mujoco.mj_step(self.model, self.data)

    def distances(self, qlog, dt):
        """Second pass: for each logged q, mj_kinematics and mj_geomDistance over robot
        primitives x obstacles (the numbers mujoco_plant.py measures inside its loop)."""
        data, out = mujoco.MjData(self.model), np.empty((len(qlog), len(self.pairs)))
        for k, q in enumerate(qlog):
            data.qpos[self.qadr] = q
            for m, ob in zip(self.mocap, self.hello["obstacles"]):
                data.mocap_pos[m] = np.add(ob["position"], np.multiply(ob["velocity"], k * dt))
            mujoco.mj_kinematics(self.model, data)
            out[k] = [mujoco.mj_geomDistance(self.model, data, g, o, 1.0, None) for g, o in self.pairs]
        return out


class Log:
    """What the loop records per step; arrays are preallocated so the loop only stores."""

    def __init__(self, steps, nq):
        self.sent = np.full(steps, np.nan)       # perf_counter when state k was written
        self.arrived = np.full(steps, np.nan)    # perf_counter when reply k was read (on time or late)
        self.on_time = np.zeros(steps, bool)
        self.lateness = np.zeros(steps)          # how late the plant itself sent state k [s]
        self.q = np.empty((steps + 1, nq))       # MuJoCo's q before step k (and after the last)
        self.serve = np.full(steps, np.nan)      # the controller's wall-clock time on reply k [s] (serve_us)
        self.serve_cpu = np.full(steps, np.nan)  # its serving thread's CPU time on it [s] (serve_cpu_us)
        self.replies = []                        # (k, parsed reply) of every reply that came
        self.tau0 = None                         # the torque of the cold call's reply
        self.last = -1                           # index of the latest reply so far
        self.errors = self.tau_nan = 0           # error lines and replies with a NaN torque


def torque(reply):
    """The reply's tau for mj_step; a NaN (null) entry, already counted, is applied as 0 as
    mujoco_plant.py does."""
    return np.nan_to_num(np.array([np.nan if x is None else x for x in reply["tau"]], float))


def record(line, log, dt):
    """Parse a reply, log it with its arrival time; returns (step index, reply, arrival). The
    reply is matched to its state by t; a line without t (an error line about a state the
    controller could not read) answers the state after the last answered one, since the
    controller answers in order. Error lines and NaN torques count wherever they arrive."""
    now = time.perf_counter()
    reply = json.loads(line)
    j = log.last + 1 if reply.get("t") is None else int(round(reply["t"] / dt))
    log.last = max(log.last, j)
    log.errors += "error" in reply
    log.tau_nan += not all(x is not None and math.isfinite(x) for x in reply.get("tau") or [None])
    if 0 <= j < len(log.arrived):
        log.arrived[j] = now
        if reply.get("serve_us") is not None:
            log.serve[j] = 1e-6 * reply["serve_us"]
        if reply.get("serve_cpu_us") is not None:
            log.serve_cpu[j] = 1e-6 * reply["serve_cpu_us"]
        log.replies.append((j, reply))
    return j, reply, now


def collect_until(reader, deadline, log, dt):
    """Sleep until `deadline` in select(), logging the (late) replies that come meanwhile, so
    their latency is measured when they arrive and not when the next step reads them."""
    while (line := reader.next_line(deadline)) is not None:
        record(line, log, dt)


def await_reply(reader, k, deadline, log, dt):
    """Read replies until the one for state k comes or the deadline passes. Earlier (stale)
    replies are logged and dropped; the one for k counts only if it is read within budget.
    Returns its parsed line, or None (a missed cycle)."""
    while (line := reader.next_line(deadline, spin=True)) is not None:
        j, reply, now = record(line, log, dt)
        if j == k:
            return reply if deadline is None or now <= deadline else None
    if reader.eof:
        sys.exit(f"controller closed its output at step {k} (t = {k * dt:.3f} s)")
    return None


def clocked_loop(plant, reader, stdin, log, steps, dt, budget):
    """Steps 1..steps-1 on the wall clock (step 0, the cold call, happened before)."""
    start, tau = time.perf_counter(), log.tau0
    gc.disable()  # a collection in the loop is a pause the budget cannot absorb
    try:
        for k in range(1, steps):
            due = start + k * dt
            log.q[k] = plant.data.qpos[plant.qadr]
            line = plant.state_line(k * dt)  # MuJoCo's state does not change while we wait
            now = time.perf_counter()
            log.lateness[k] = max(0.0, now - due)
            if due - now > SPIN_S:
                collect_until(reader, due - SPIN_S, log, dt)
            while time.perf_counter() < due:
                pass
            log.sent[k] = sent = time.perf_counter()
            log.lateness[k] = max(log.lateness[k], sent - due)
            os.write(stdin, line)
            if (reply := await_reply(reader, k, sent + budget, log, dt)) is not None:
                log.on_time[k] = True
                tau = torque(reply)
            plant.step(k * dt, tau)
    finally:
        gc.enable()
    log.q[steps] = plant.data.qpos[plant.qadr]
    return start, time.perf_counter()


def drain(child, reader, log, dt):
    """EOF to the controller, then everything it still writes: late replies and, with
    --summary, its summary line {"summary": {...}, "error_lines": n}."""
    child.stdin.close()
    summary, deadline = None, time.perf_counter() + DRAIN_S
    while (line := reader.next_line(deadline)) is not None:
        if b'"summary"' in line and "summary" in (obj := json.loads(line)):
            summary = obj
        else:
            record(line, log, dt)
    try:
        child.wait(timeout=10)
    except subprocess.TimeoutExpired:
        child.kill()
    return summary


def start_busy():
    """A spinning process that keeps the other core busy (the load a robot PC also carries)."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def run(args, run_index, period, urdf):
    """One run: controller and plant up, the cold call, the clocked loop, the summary."""
    cmd, load = controller_command(args, run_index, period), os.getloadavg()[0]
    child = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0)  # stderr passes through
    busy = None
    try:
        reader = LineReader(child.stdout.fileno())
        if (first := reader.next_line(None)) is None:
            sys.exit(f"{' '.join(cmd)}: no hello line (exit code {child.wait()})")
        hello = json.loads(first)
        plant = Plant(args, hello, urdf)
        dt, steps = hello["plant_dt"], int(round(args.duration / hello["plant_dt"]))
        log = Log(steps, len(plant.qadr))
        asked = "not passed (--no-realtime-flag)" if args.no_realtime_flag else ("scenario's" if period is None else period)
        print(f"run {hello['run']} ({hello['label']}, {hello['method']}), MPC period {asked} (hello: "
              f"{hello.get('mpc_period')} s), budget {args.budget_us:g} us, busy {args.busy}: {' '.join(cmd[1:])}", flush=True)
        if args.busy:
            busy = start_busy()
        log.q[0] = plant.data.qpos[plant.qadr]
        log.sent[0] = time.perf_counter()
        os.write(child.stdin.fileno(), plant.state_line(0.0))
        cold = await_reply(reader, 0, None, log, dt)  # the cold solve: no time limit
        log.on_time[0], log.tau0 = True, torque(cold)
        plant.step(0.0, log.tau0)
        start, end = clocked_loop(plant, reader, child.stdin.fileno(), log, steps, dt, args.budget_us * 1e-6)
        controller = drain(child, reader, log, dt)
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
        if child.poll() is None:
            child.kill()
            child.wait()
    dist = plant.distances(log.q, dt)
    s = summarize(args, hello, plant, log, dist, period, end - start, controller)
    s["load_avg_1min_before"] = load  # other work on the 2 cores shows up as misses and overruns
    return s, log, dist


def longest_run(mask):
    """Longest stretch of consecutive True values."""
    best = cur = 0
    for m in mask:
        cur = cur + 1 if m else 0
        best = max(best, cur)
    return best


def percentiles_us(x):
    x = np.asarray(x)
    if not len(x):
        return {"p50": None, "p99": None, "p99_9": None, "max": None}
    p = lambda q: float(1e6 * np.percentile(x, q, method="higher"))
    return {"p50": p(50), "p99": p(99), "p99_9": p(99.9), "max": float(1e6 * x.max())}


def attribute_misses(missed, serve, serve_cpu, budget):
    """Who lost a missed cycle. The controller reports its own time on each reply, from reading
    the state line to writing the answer: on the wall clock (serve_us) and as its serving
    thread's CPU time (serve_cpu_us, which does not grow while the thread is preempted or the
    machine stalls). A miss whose reply cost the controller more than half the budget of CPU
    time (wall-clock time where no CPU time is given), or that never came, is the controller's;
    one it answered quickly was lost outside it (pipes, scheduler, or a stall of the whole
    machine: see machine_probe)."""
    own = np.where(np.isfinite(serve_cpu), serve_cpu, serve)
    slow = ~(own <= budget / 2)  # NaN (no reply, or an older binary) counts as slow
    return {"controller_misses": int((missed & slow).sum()),
            "misses_outside_controller": int((missed & ~slow).sum()),
            "serve_us": percentiles_us(serve[np.isfinite(serve)]),
            "serve_cpu_us": percentiles_us(serve_cpu[np.isfinite(serve_cpu)])}


def probe_machine(seconds, priority):
    """The machine's own clock hiccups, with no controller: a loop paced at 1 kHz as the plant is
    (sleep, then spin; SCHED_FIFO when allowed), counting steps it reached more than 100 us
    late. A virtual machine can stall a real-time thread for hundreds of microseconds now and
    then; a miss at such a moment is the machine's, whatever the controller does."""
    gc.disable()
    start, late = time.perf_counter(), []
    try:
        for k in range(1, int(seconds * 1000)):
            due = start + k * 1e-3
            if (wait := due - time.perf_counter() - SPIN_S) > 0:
                time.sleep(wait)
            while (now := time.perf_counter()) < due:
                pass
            if now - due > 100e-6:
                late.append(now - due)
    finally:
        gc.enable()
    return {"seconds": seconds, "priority": priority, "steps_over_100us_late": len(late),
            "max_lateness_us": float(1e6 * max(late)) if late else 0.0}


def summarize(args, hello, plant, log, dist, period, wall, controller):
    """The per-run summary: misses and latencies on the clock, what the replies said about the
    MPC, and the clearance on MuJoCo's state."""
    dt, steps = hello["plant_dt"], len(log.sent)
    timed = np.arange(1, steps)                  # step 0 is the untimed cold call
    missed = ~log.on_time[timed]
    latency = (log.arrived - log.sent)[timed]
    late = latency[missed & np.isfinite(latency)]
    mpc = [(k, r["mpc"]) for k, r in log.replies if r.get("mpc")]
    statuses = {}
    for _, m in mpc:
        statuses[m.get("status")] = statuses.get(m.get("status"), 0) + 1
    ages = [r["plan_age_s"] for _, r in log.replies if r.get("plan_age_s") is not None]
    rates = [r["mpc_rate_hz"] for _, r in sorted(log.replies, key=lambda x: x[0]) if r.get("mpc_rate_hz") is not None]
    i, p = np.unravel_index(np.argmin(dist), dist.shape)
    md = float(dist[i, p])
    return {
        "scenario": hello["scenario"], "run": hello["run"], "label": hello["label"], "method": hello["method"],
        "realtime_flag": not args.no_realtime_flag, "budget_us": args.budget_us,
        "mpc_period": "scenario" if period is None else period, "hello_mpc_period": hello.get("mpc_period"),
        "hello_execution": hello.get("execution"), "hello_deadline_s": hello.get("deadline_s"),
        "hello_latency_compensation": hello.get("latency_compensation"),
        "busy": args.busy, "plant_priority": args.plant_priority,
        "controller_rt_priority": None if args.no_realtime_flag or args.controller_rt_priority <= 0 else args.controller_rt_priority,
        "plant_dt": dt, "steps": steps, "timed_steps": len(timed), "wall_duration_s": wall,
        "missed_cycles": int(missed.sum()), "longest_miss_run": longest_run(missed),
        "reply_latency_us": percentiles_us(latency[~missed]),
        "late_replies_received": int(len(late)), "late_reply_latency_max_us": float(1e6 * late.max()) if len(late) else None,
        "replies_never_received": int((missed & ~np.isfinite(latency)).sum()),
        **attribute_misses(missed, log.serve[timed], log.serve_cpu[timed], 1e-6 * args.budget_us),
        "plant_overruns": int((log.lateness[timed] > dt).sum()),
        "plant_send_lateness_max_us": float(1e6 * log.lateness[timed].max()) if len(timed) else None,
        "plan_age_mean_s": float(np.mean(ages)) if ages else None, "plan_age_max_s": float(np.max(ages)) if ages else None,
        "mpc_calls": len(mpc), "mpc_calls_on_time_replies": sum(bool(log.on_time[k]) for k, _ in mpc),
        "mpc_rate_reached_hz": sum(k > 0 for k, _ in mpc) / wall if wall > 0 else None,
        "controller_mpc_rate_hz": rates[-1] if rates else None,
        "mpc_status_counts": statuses, "deadline_calls": statuses.get("deadline", 0),
        "holding_replies": sum(bool(r.get("holding")) for _, r in log.replies),
        "min_distance_m": md, "min_distance_t_s": i * dt,
        "min_distance_pair": f"{plant.model.geom(plant.pairs[p][0]).name} / {plant.model.geom(plant.pairs[p][1]).name}",
        "d_th1": hello["d_th1"], "min_distance_ok": bool(md >= hello["d_th1"]),
        "error_lines": log.errors, "nan_commands": log.tau_nan,
        "model_file": str(args.mjcf or URDF), "frame_error_vs_urdf": plant.frame_error,
        "controller_error_lines": None if controller is None else controller.get("error_lines"),
        "controller_summary": None if controller is None else controller.get("summary"),
    }


def report(s):
    """The printed line of a run."""
    lat = s["reply_latency_us"]
    us = lambda x: "-" if x is None else f"{x:.0f}"
    age = "-" if s["plan_age_mean_s"] is None else f"{1e3 * s['plan_age_mean_s']:.1f}/{1e3 * s['plan_age_max_s']:.1f} ms"
    rate = "-" if s["controller_mpc_rate_hz"] is None else f"{s['controller_mpc_rate_hz']:.1f}"
    print(f"  {s['missed_cycles']} missed of {s['timed_steps']} ({s['controller_misses']} by the controller, "
          f"{s['misses_outside_controller']} outside it; longest run {s['longest_miss_run']}), reply p50/p99/p99.9/max "
          f"{us(lat['p50'])}/{us(lat['p99'])}/{us(lat['p99_9'])}/{us(lat['max'])} us, plant overruns {s['plant_overruns']}; "
          f"plan age mean/max {age}; MPC {s['mpc_calls']} calls, {s['mpc_rate_reached_hz']:.1f} Hz reached "
          f"(controller says {rate}), {s['mpc_status_counts']}, {s['deadline_calls']} deadline; "
          f"min distance {s['min_distance_m']:.4f} m ({s['min_distance_pair']}, t = {s['min_distance_t_s']:.3f} s), "
          f"d_th1 = {s['d_th1']}; {s['error_lines']} errors, {s['nan_commands']} NaN", flush=True)


def tag(s):
    """File stem of a run: run index, MPC period, busy."""
    p = s["mpc_period"]
    period = "scenario" if p == "scenario" else ("fast" if p == 0 else f"period{p:g}")
    return f"run{s['run']}-{period}-budget{s['budget_us']:g}us" + ("-busy" if s["busy"] else "")


def figure(out, s, log, dist):
    """Reply latency per step (log y) with the budget and the misses; min distance vs t."""
    t = np.arange(len(log.sent)) * s["plant_dt"]
    lat = 1e6 * (log.arrived - log.sent)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    ok, miss = log.on_time.copy(), ~log.on_time
    ok[0] = miss[0] = False  # the cold call is not on the clock
    a1.semilogy(t[ok], lat[ok], ".", ms=2, label="reply (on time)")
    late = miss & np.isfinite(lat)
    a1.semilogy(t[late], lat[late], "rx", ms=4, label=f"missed: reply came late ({late.sum()})")
    never = miss & ~np.isfinite(lat)
    if never.any():
        a1.semilogy(t[never], np.full(never.sum(), 3 * s["budget_us"]), "rv", ms=4, label=f"missed: never came ({never.sum()})")
    a1.axhline(s["budget_us"], color="r", ls="--", label=f"budget {s['budget_us']:g} us")
    a1.set(ylabel="reply latency [us]", title=f"{s['label']}: {s['missed_cycles']} missed cycles, MPC period {s['mpc_period']}"
           + (", busy" if s["busy"] else ""))
    a1.set_ylim(top=10 * max(np.nanmax(lat[1:], initial=s["budget_us"]), s["budget_us"]))
    a1.legend(fontsize=7, loc="upper left", ncol=4)
    a2.plot(np.arange(len(dist)) * s["plant_dt"], dist.min(axis=1), lw=1, label="min over robot primitives x obstacles")
    a2.axhline(s["d_th1"], color="r", ls="--", label="d_th1")
    a2.set(xlabel="t [s]", ylabel="distance on MuJoCo [m]", ylim=(min(0, dist.min()), 0.3))
    a2.legend(fontsize=7)
    fig.savefig(out / f"{tag(s)}-wallclock.png", dpi=120)
    plt.close(fig)


def parse_periods(text):
    """--mpc-periods: None (the scenario's), or a list of seconds where 'fast' means 0."""
    if text is None:
        return [None]
    return [0.0 if p.strip().lower() == "fast" else float(p) for p in text.split(",")]


def failures(s, max_misses, max_controller_misses):
    why = []
    if s["controller_misses"] > max_controller_misses:
        why.append(f"{s['controller_misses']} cycles missed by the controller > --max-controller-misses {max_controller_misses}")
    if s["missed_cycles"] > max_misses:
        why.append(f"{s['missed_cycles']} missed cycles > --max-misses {max_misses}")
    if s["method"] != "fddp-barrier" and s["min_distance_m"] < s["d_th1"] - 1e-9:
        why.append(f"min distance {s['min_distance_m']:.4f} m < d_th1 = {s['d_th1']} m")
    if s["nan_commands"]:
        why.append(f"{s['nan_commands']} NaN commands")
    if s["error_lines"]:
        why.append(f"{s['error_lines']} error lines")
    return why


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tompc", default=str(REPO / "target/release/tompc"), help="controller binary")
    ap.add_argument("--scenario", default="obstacle-avoidance")
    ap.add_argument("--runs", "--run", default="4", help="run index or comma list (default 4: ADMM T = 30)")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated = wall seconds (default 3.0)")
    ap.add_argument("--budget-us", type=float, default=300.0, help="reply budget after sending a state [us] (default 300)")
    ap.add_argument("--mpc-periods", help="comma list of MPC periods [s], 'fast' or 0 = as fast as the worker can "
                    "(default: the scenario's, no --mpc-period passed)")
    ap.add_argument("--busy", action="store_true", help="keep the other core busy with a spinning process")
    ap.add_argument("--rt-priority", type=int, default=80, help="SCHED_FIFO priority of the plant (0 = don't; default 80)")
    ap.add_argument("--controller-rt-priority", type=int, default=80, help="--rt-priority for the controller (0 = don't pass; default 80)")
    ap.add_argument("--max-misses", type=int, default=0, help="exit code 1 if a run misses more cycles (default 0); "
                    "a miss the controller caused (controller_misses) always fails")
    ap.add_argument("--max-controller-misses", type=int, default=0,
                    help="exit code 1 if the controller itself missed more cycles (default 0)")
    ap.add_argument("--probe-seconds", type=float, default=3.0,
                    help="first measure the machine's own clock hiccups for this long, with no controller (0 = don't)")
    ap.add_argument("--mjcf", default=str(REFERENCE_MJCF) if REFERENCE_MJCF.exists() else "none",
                    help="MuJoCo model file, or 'none' for the repository URDF (the default when the reference is absent)")
    ap.add_argument("--out", help="output folder (default: out/mujoco-wallclock)")
    ap.add_argument("--no-realtime-flag", action="store_true", help=argparse.SUPPRESS)  # test with a binary without --realtime
    args = ap.parse_args()
    # SIGTERM as an exception, so the `finally` blocks stop the controller and the busy child
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    args.mjcf = None if args.mjcf.lower() == "none" else Path(args.mjcf)
    args.plant_priority = set_rt_priority(args.rt_priority)
    urdf, out = Urdf(URDF), Path(args.out or "out/mujoco-wallclock")
    out.mkdir(parents=True, exist_ok=True)
    probe = probe_machine(args.probe_seconds, args.plant_priority) if args.probe_seconds > 0 else None
    if probe:
        print(f"machine probe (no controller, {probe['seconds']} s paced at 1 kHz, plant priority "
              f"{probe['priority']}): {probe['steps_over_100us_late']} steps over 100 us late, "
              f"max {probe['max_lateness_us']:.0f} us", flush=True)
    summaries, failed = [], False
    for r in map(int, args.runs.split(",")):
        for period in parse_periods(args.mpc_periods):
            s, log, dist = run(args, r, period, urdf)
            s["machine_probe"] = probe
            report(s)
            figure(out, s, log, dist)
            summaries.append(s)
            if why := failures(s, args.max_misses, args.max_controller_misses):
                print(f"FAIL run {s['run']} ({s['label']}, period {s['mpc_period']}): " + "; ".join(why), file=sys.stderr)
                failed = True
    (out / "summary.json").write_text(json.dumps(summaries, indent=2) + "\n")
    print(f"wrote {out}/summary.json and {len(summaries)} figures")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
