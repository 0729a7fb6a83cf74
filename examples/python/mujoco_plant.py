#!/usr/bin/env python3
"""Drive `tompc control` with a MuJoCo plant and measure obstacle distances on MuJoCo's state.

The controller normally runs against a plant built from its own model. MuJoCo is a simulator
that shares no code with it, so a run here checks two things: the line-JSON protocol
(docs/protocol.md) works in lock-step at 1 kHz, and the clearance the controller promises
(distance >= d_th1 for the ADMM methods) also holds on a plant it did not write.
Usage: see README.md in this folder.
"""
import argparse, json, math, subprocess, sys, time, tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np

REPO = Path(__file__).resolve().parents[2]
URDF = REPO / "problems/assets/panda.urdf"
# the reference model beside the checkout (../shared/reference/), when there is one
REFERENCE_MJCF = REPO.parent / "shared/reference/mujoco-panda-nomesh.xml"
G = mujoco.mjtGeom
REPLAY_EVERY = 10  # plant steps per replay row (10 ms at 1 kHz, the scenarios' log rate)


def origin(el):
    """4x4 pose of the <origin> child of a URDF element; rpy means R = Rz(y) Ry(p) Rx(r)."""
    o, T = el.find("origin"), np.eye(4)
    if o is not None:
        r, p, y = map(float, o.get("rpy", "0 0 0").split())
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        T[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], [-sp, cp * sr, cp * cr]]
        T[:3, 3] = list(map(float, o.get("xyz", "0 0 0").split()))
    return T


def quat(R):
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, float).ravel())
    return q


def mj_name(urdf_name, names):
    """Our URDF's names in a model: panda_linkK -> linkK, panda_jointK -> jointK, panda_hand ->
    hand, panda_leftfinger -> left_finger (the reference MJCF); or unchanged (URDF import)."""
    short = urdf_name.removeprefix("panda_")
    return next((n for n in (urdf_name, short, short.replace("finger", "_finger")) if n in names), None)


class Urdf:
    """What the script needs from problems/assets/panda.urdf: the joint tree (to hang geoms on
    the right body and to check MuJoCo's frames) and the <collision> primitives."""

    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.joints = {}  # child link -> (parent link, type, origin, axis, joint name)
        for j in root.iter("joint"):
            axis = j.find("axis")
            self.joints[j.find("child").get("link")] = (
                j.find("parent").get("link"), j.get("type"), origin(j),
                None if axis is None else np.array(axis.get("xyz").split(), float), j.get("name"))
        self.collisions = {l.get("name"): self.primitives(l) for l in root.iter("link")}

    @staticmethod
    def primitives(link):
        """(name, geom type, size, pose) per primitive. A capsule written as a cylinder plus two
        end spheres ("capsule:LABEL:cylinder|cap_a|cap_b") becomes one capsule, exactly as
        tompc's multibody/src/urdf.rs add_collisions reads it; so no MuJoCo cylinder (whose
        distance mj_geomDistance only finds by iterative GJK) is measured for our Panda."""
        els = {c.get("name"): c for c in link.findall("collision")}
        out, used = [], set()
        for name, c in els.items():
            cyl = c.find("geometry/cylinder")
            if cyl is None or not (name.startswith("capsule:") and name.endswith(":cylinder")):
                continue
            label, r, half, T = name[8:-9], float(cyl.get("radius")), float(cyl.get("length")) / 2, origin(c)
            caps = [f"capsule:{label}:cap_a", f"capsule:{label}:cap_b"]
            if all(n in els and els[n].find("geometry/sphere") is not None
                   and abs(float(els[n].find("geometry/sphere").get("radius")) - r) < 1e-9
                   and np.allclose(np.abs((np.linalg.inv(T) @ origin(els[n]))[:3, 3]), [0, 0, half], atol=1e-6)
                   for n in caps):
                out.append((f"capsule:{label}", G.mjGEOM_CAPSULE, [r, half, 0], T))
                used |= {name, *caps}
        for name, c in els.items():
            g = c.find("geometry")[0]
            if name in used or g.tag not in ("sphere", "box", "cylinder"):
                continue
            size = ([float(s) / 2 for s in g.get("size").split()] if g.tag == "box"
                    else [float(g.get("radius")), float(g.get("length", 0)) / 2, 0])
            out.append((name, {"sphere": G.mjGEOM_SPHERE, "box": G.mjGEOM_BOX, "cylinder": G.mjGEOM_CYLINDER}[g.tag], size, origin(c)))
        return out

    def world_pose(self, link, q):
        """Forward kinematics of the URDF alone (q: joint name -> angle)."""
        if link not in self.joints:
            return np.eye(4)
        parent, kind, T, axis, jname = self.joints[link]
        if kind in ("revolute", "continuous"):
            qq, R = np.zeros(4), np.zeros(9)
            mujoco.mju_axisAngle2Quat(qq, axis, q[jname])
            mujoco.mju_quat2Mat(R, qq)
            T = T @ np.block([[R.reshape(3, 3), np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
        return self.world_pose(parent, q) @ T

    def anchor(self, link, names):
        """(model body, pose of `link` in it): a link the model lacks (panda_link8, panda_tcp)
        hangs on its nearest ancestor through fixed joints."""
        if (b := mj_name(link, names)) is not None:
            return b, np.eye(4)
        parent, kind, T, _, _ = self.joints[link]
        assert kind == "fixed", f"URDF link {link} is neither in the model nor fixed to one that is"
        b, Tp = self.anchor(parent, names)
        return b, Tp @ T


def build_plant(mjcf, hello, urdf):
    """The plant: the reference MJCF, or the URDF through MuJoCo's importer with the MJCF's
    armature 0.1 and damping 1 on the arm joints. Changed only for torque control and
    measuring: fingers locked at 0 (their joints deleted, i.e. welded), no contacts anywhere,
    timestep = plant_dt, and contype-0 geoms for the robot's collision primitives, the
    obstacles (mocap bodies, so they can move) and a site at the tool frame."""
    spec = mujoco.MjSpec.from_file(str(mjcf or URDF))
    spec.compiler.fusestatic = False      # URDF import: keep panda_hand etc. as bodies (URDF link frames)
    spec.compiler.discardvisual = False   # ... and do not drop contype-0 geoms as "visual"
    arm = {j.removeprefix("panda_") for j in hello["joints"]}
    for e in list(spec.equalities):       # the MJCF's finger coupling
        spec.delete(e)
    for j in list(spec.joints):
        if j.name.removeprefix("panda_") not in arm:
            spec.delete(j)
        elif mjcf is None:
            j.armature, j.damping = 0.1, [1.0, 0, 0]  # MuJoCo 4 stores damping as [linear, ...]
    for g in spec.geoms:                  # e.g. the importer's collision geoms
        g.contype = g.conaffinity = 0
    spec.option.timestep = hello["plant_dt"]
    names, robot = {b.name for b in spec.bodies}, []
    for link, prims in urdf.collisions.items():
        for pname, kind, size, T in prims:
            b, Tb = urdf.anchor(link, names)
            P = Tb @ T
            robot.append(spec.body(b).add_geom(name=f"{link}/{pname}", type=kind, size=size, pos=P[:3, 3],
                                               quat=quat(P[:3, :3]), contype=0, conaffinity=0).name)
    b, T = urdf.anchor(hello["tool_frame"], names)
    spec.body(b).add_site(name="tool", pos=T[:3, 3], quat=quat(T[:3, :3]))
    for k, o in enumerate(hello["obstacles"]):
        kind, size = {"sphere": (G.mjGEOM_SPHERE, [o["radius"], 0, 0]), "box": (G.mjGEOM_BOX, o["half_extents"]),
                      "capsule": (G.mjGEOM_CAPSULE, [o["radius"], o["half_length"] or 0, 0]),
                      "cylinder": (G.mjGEOM_CYLINDER, [o["radius"], o["half_length"] or 0, 0])}[o["shape"]]
        spec.worldbody.add_body(name=f"obstacle{k}", mocap=True, pos=o["position"], quat=quat(o["rotation"])).add_geom(
            name=f"obstacle:{o['name']}", type=kind, size=size, contype=0, conaffinity=0)
    return spec.compile(), robot


def frame_error(model, urdf, hello):
    """Largest mismatch between MuJoCo's body frames and the URDF link frames at q0. The probe
    geoms are placed in URDF link frames, so a frame mismatch would falsify every distance."""
    data, q = mujoco.MjData(model), dict(zip(hello["joints"], hello["q0"]))
    jn, bn = {model.joint(i).name for i in range(model.njnt)}, {model.body(i).name for i in range(model.nbody)}
    for j, v in q.items():
        data.qpos[model.joint(mj_name(j, jn)).qposadr[0]] = v
    mujoco.mj_kinematics(model, data)
    err = 0.0
    for link in urdf.collisions:
        if (b := mj_name(link, bn)) is not None:
            T = urdf.world_pose(link, q)
            err = max(err, np.abs(data.body(b).xpos - T[:3, 3]).max(), np.abs(data.body(b).xmat.reshape(3, 3) - T[:3, :3]).max())
    return err


class Scene:
    """A run of `duration` on MuJoCo: its data, set to the hello line's initial state, the
    joints' qpos/qvel addresses, the obstacles' mocap bodies, the (robot geom, obstacle)
    distance pairs, the plant step and the number of steps."""

    def __init__(self, model, robot, hello, duration):
        self.model, self.hello = model, hello
        self.dt, self.steps = hello["plant_dt"], int(round(duration / hello["plant_dt"]))
        self.data, jn = mujoco.MjData(model), {model.joint(i).name for i in range(model.njnt)}
        joints = [model.joint(mj_name(j, jn)) for j in hello["joints"]]
        self.qadr, self.vadr = [j.qposadr[0] for j in joints], [j.dofadr[0] for j in joints]
        self.data.qpos[self.qadr], self.data.qvel[self.vadr] = hello["q0"], hello["v0"]
        obstacles = [model.geom(f"obstacle:{o['name']}").id for o in hello["obstacles"]]
        self.mocap = [model.body_mocapid[model.geom_bodyid[o]] for o in obstacles]
        self.pairs = [(model.geom(g).id, o) for g in robot for o in obstacles]

    def observe(self, t, dist, tool):
        """Moves the obstacles to time t, updates the geom poses of the current state (the one
        the controller gets next) and appends the pair distances and the tool position."""
        model, data = self.model, self.data
        for m, ob in zip(self.mocap, self.hello["obstacles"]):
            data.mocap_pos[m] = np.add(ob["position"], np.multiply(ob["velocity"], t))
        mujoco.mj_kinematics(model, data)
        dist.append([mujoco.mj_geomDistance(model, data, g, o, 1.0, None) for g, o in self.pairs])
        tool.append(data.site("tool").xpos.copy())

    def times(self, dist, tool):
        """The times t = k dt at which the controller is asked for a torque; each state, the
        last one included, is observed first."""
        for k in range(self.steps + 1):
            t = k * self.dt
            self.observe(t, dist, tool)
            if k < self.steps:
                yield t

    def step(self, tau):
        """Applies `tau` (a NaN as 0) and advances MuJoCo by one step."""
        self.data.qfrc_applied[self.vadr] = np.nan_to_num(tau)
        mujoco.mj_step(self.model, self.data)


def run(args, run_index, urdf):
    """One run in lock-step: state line out, command line in, its tau applied, one mj_step."""
    cmd = [args.tompc, "control", "--scenario", args.scenario, "--summary"] + ([] if run_index is None else ["--run", str(run_index)])
    child = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)  # stderr passes through
    if not (first := child.stdout.readline()):
        sys.exit(f"{' '.join(cmd)}: no hello line (exit code {child.wait()})")
    hello = json.loads(first)
    model, robot = build_plant(args.mjcf, hello, urdf)
    plant = "mujoco reference MJCF" if args.mjcf else "mujoco from URDF, armature 0.1, damping 1"
    if (ferr := frame_error(model, urdf, hello)) > 1e-6:
        sys.exit(f"MuJoCo body frames differ from the URDF link frames by {ferr:.2e}: the distances would be wrong")
    integrator = mujoco.mjtIntegrator(model.opt.integrator).name
    print(f"run {hello['run']} ({hello['label']}, {hello['method']}): plant = {plant} ({args.mjcf or URDF}), "
          f"integrator {integrator}, frame check vs URDF {ferr:.1e}", flush=True)
    scene = Scene(model, robot, hello, args.duration)
    data, qadr, vadr, pairs, dt, steps = scene.data, scene.qadr, scene.vadr, scene.pairs, scene.dt, scene.steps
    dist, tool, round_trips, solve, statuses, rows = [], [], [], [], {}, []
    errors = nans = holding = contacts = 0
    wall = time.perf_counter()
    for k, t in enumerate(scene.times(dist, tool)):
        if k % REPLAY_EVERY == 0:  # the 3D replay's rows (tompc replay), at the scenarios' log rate
            rows.append({"t": t, "q": data.qpos[qadr].tolist()} | ({"solve_time_s": solve[-1][1]} if solve else {}))
        t0 = time.perf_counter()
        child.stdin.write(json.dumps({"t": t, "q": data.qpos[qadr].tolist(), "v": data.qvel[vadr].tolist()}) + "\n")
        child.stdin.flush()
        if not (reply := child.stdout.readline()):
            sys.exit(f"controller closed its output at t = {t} (exit code {child.wait()})")
        round_trip, line = time.perf_counter() - t0, json.loads(reply)
        if "error" in line:  # its tau is gravity compensation: apply it and go on (protocol.md)
            errors += 1
            print(f"  protocol error at t = {t:.3f}: {line['error']}", file=sys.stderr)
        tau = np.array([np.nan if x is None else x for x in line["tau"]], float)
        nans += not np.isfinite(tau).all()
        holding += bool(line.get("holding"))
        if line.get("mpc"):
            statuses[line["mpc"]["status"]] = statuses.get(line["mpc"]["status"], 0) + 1
            solve.append((t, line["mpc"]["solve_time_s"]))
        else:
            round_trips.append(round_trip)
        scene.step(tau)
        contacts += data.ncon
    child.stdin.close()  # EOF: with --summary the controller answers with its summary line
    controller = next((json.loads(l)["summary"] for l in child.stdout if l.startswith('{"summary"')), None)
    child.wait()
    wall = time.perf_counter() - wall
    dist, tool = np.array(dist), np.array(tool)
    i, p = np.unravel_index(np.argmin(dist), dist.shape)
    warm = np.array([s for _, s in solve[1:]] or [np.nan])
    scen = REPO / "configs/scenarios" / f"{args.scenario}.toml"
    task = tomllib.loads(scen.read_text()).get("task", {}) if scen.exists() else {}
    goal = tool[0] + task["goal_offset"] if task.get("kind") == "reach" else None  # goal = tool start + offset
    p99 = lambda x: float(np.percentile(x, 99, method="higher")) if len(x) else None
    s = {"scenario": hello["scenario"], "run": hello["run"], "label": hello["label"], "method": hello["method"],
         "plant": plant, "model_file": str(args.mjcf or URDF), "integrator": integrator, "frame_error_vs_urdf": ferr,
         "duration_s": steps * dt, "steps": steps, "distance_pairs": len(pairs),
         "min_distance_m": float(dist[i, p]), "min_distance_t_s": i * dt,
         "min_distance_pair": f"{model.geom(pairs[p][0]).name} / {model.geom(pairs[p][1]).name}",
         "d_th1": hello["d_th1"], "min_distance_ok": bool(dist[i, p] >= hello["d_th1"]),
         "protocol_errors": errors, "nan_commands": nans, "holding_steps": holding, "contacts": contacts,
         "mpc_calls": len(solve), "mpc_status_counts": statuses, "cold_solve_time_s": solve[0][1] if solve else None,
         "warm_solve_time_avg_s": float(np.mean(warm)), "warm_solve_time_max_s": float(np.max(warm)), "warm_solve_time_p99_s": p99(warm),
         "protocol_round_trip_median_s": float(np.median(round_trips)) if round_trips else None,
         "protocol_round_trip_p99_s": p99(round_trips),
         "final_tool_error_m": None if goal is None else float(np.linalg.norm(tool[-1] - goal)),
         "wall_time_s": wall, "controller_summary": controller}
    print(f"  min distance {s['min_distance_m']:.4f} m ({s['min_distance_pair']}, t = {s['min_distance_t_s']:.3f} s), "
          f"d_th1 = {s['d_th1']}; {errors} errors, {nans} NaN, {holding} holding, MPC {statuses}; warm solve avg "
          f"{1e3 * s['warm_solve_time_avg_s']:.2f} ms; round trip (non-MPC steps) median "
          f"{1e6 * s['protocol_round_trip_median_s']:.0f} us, p99 {1e6 * s['protocol_round_trip_p99_s']:.0f} us; wall {wall:.2f} s", flush=True)
    replay = {"run": hello["run"], "label": f"{hello['label']} (MuJoCo)", "rows": rows}
    return s, dist, tool, solve, [model.geom(g).name for g, _ in pairs], goal, hello, replay


def write_replay(out, scenario, runs, tompc):
    """replay.json in tompc's replay-log format (the obstacles move as the scenario says, as
    they do here), and its 3D page replay.html written by `tompc replay`."""
    log = {"format": "tompc-replay/1", "scenario": scenario, "source": "mujoco", "runs": runs}
    (out / "replay.json").write_text(json.dumps(log) + "\n")
    subprocess.run([tompc, "replay", str(out / "replay.json")], check=True, stdout=subprocess.DEVNULL)


def figures(out, s, dist, tool, solve, labels, goal, hello, _replay=None):
    """Distance per pair with the d_th1 line, tool path in X-Y, solve time per MPC call."""
    stem, t = out / f"run{s['run']}", np.arange(len(dist)) * s["duration_s"] / s["steps"]
    fig, ax = plt.subplots(figsize=(8, 5))
    for rank, j in enumerate(np.argsort(dist.min(axis=0))):  # label the six closest pairs
        ax.plot(t, dist[:, j], lw=1, label=labels[j] if rank < 6 else None)
    ax.axhline(s["d_th1"], color="r", ls="--", label="d_th1")
    ax.set(xlabel="t [s]", ylabel="distance on MuJoCo [m]", ylim=(min(0, dist.min()), 0.3), title=f"{s['label']} ({s['plant']})")
    ax.legend(fontsize=7)
    fig.savefig(f"{stem}-distance.png", dpi=120)
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot(tool[:, 0], tool[:, 1], label=f"tool ({hello['tool_frame']})")
    for o in hello["obstacles"]:
        ax.plot(*o["position"][:2], "ko", label=f"{o['name']} (centre at t = 0)")
        if o["shape"] == "sphere":
            ax.add_patch(plt.Circle(o["position"][:2], o["radius"], fill=False, color="k"))
    if goal is not None:
        ax.plot(*goal[:2], "g*", ms=12, label="goal")
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title=f"{s['label']}: tool path")
    ax.legend(fontsize=7)
    fig.savefig(f"{stem}-tool-path.png", dpi=120)
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.semilogy([c for c, _ in solve], [1e3 * x for _, x in solve], ".-")
    ax.set(xlabel="t [s]", ylabel="solve time [ms]", title=f"{s['label']}: MPC solve time per call (first = cold)")
    fig.savefig(f"{stem}-solve-times.png", dpi=120)
    plt.close("all")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tompc", default=str(REPO / "target/release/tompc"), help="controller binary")
    ap.add_argument("--scenario", default="obstacle-avoidance")
    ap.add_argument("--runs", "--run", help="run index or comma list, e.g. 4,0 (default: the controller's)")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated seconds (default 3.0)")
    ap.add_argument("--mjcf", default=str(REFERENCE_MJCF) if REFERENCE_MJCF.exists() else "none",
                    help="MuJoCo model file, or 'none' for the repository URDF (the default when the reference is absent)")
    ap.add_argument("--out", help="output folder (default: out/mujoco-<scenario>-run<N>[-<M>...])")
    args = ap.parse_args()
    args.mjcf = None if args.mjcf.lower() == "none" else Path(args.mjcf)
    urdf, wall = Urdf(URDF), time.perf_counter()
    results = [run(args, r, urdf) for r in ([None] if args.runs is None else map(int, args.runs.split(",")))]
    summaries = [r[0] for r in results]
    out = Path(args.out or f"out/mujoco-{args.scenario}-run" + "-".join(str(s["run"]) for s in summaries))
    out.mkdir(parents=True, exist_ok=True)
    for r in results:
        figures(out, *r)
    (out / "summary.json").write_text(json.dumps(summaries[0] if len(summaries) == 1 else summaries, indent=2) + "\n")
    write_replay(out, args.scenario, [r[-1] for r in results], args.tompc)
    print(f"wrote {out}/summary.json, figures and replay.html; total wall time {time.perf_counter() - wall:.2f} s")
    failed = False
    for s in summaries:
        why = ([f"{s['protocol_errors']} protocol error lines"] if s["protocol_errors"] else []) \
            + ([f"{s['nan_commands']} NaN commands"] if s["nan_commands"] else []) \
            + ([f"min distance {s['min_distance_m']:.4f} m < d_th1 = {s['d_th1']} m"]
               if s["method"] != "fddp-barrier" and s["min_distance_m"] < s["d_th1"] - 1e-9 else [])
        if why:
            print(f"FAIL run {s['run']} ({s['label']}): " + "; ".join(why), file=sys.stderr)
            failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
