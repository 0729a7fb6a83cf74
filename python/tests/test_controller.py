"""The ToMPC controller from Python: fed the state sequence of the Rust closed loop (our plant
and the same controller, recorded by the fixture generator) it answers with the same torques
to 1e-12, and reports its calls and statistics."""

import numpy as np
import pytest

import tompc


def test_torques_equal_the_rust_closed_loop(rust_values):
    rec = rust_values["closed_loop"]
    c = tompc.Controller(rec["scenario"], run=rec["run"])
    assert c.nv == 7
    calls = 0
    for k, (t, q, v, tau) in enumerate(zip(rec["t"], rec["q"], rec["v"], rec["tau"])):
        out = c.tick(t, np.array(q), np.array(v))
        assert out.shape == (7,)
        err = float(np.abs(out - np.array(tau)).max())
        assert err <= 1e-12, f"step {k}: {err:.3e}"
        cmd = c.command()
        if cmd["mpc"] is not None:
            calls += 1
            assert cmd["mpc"]["status"] != "refused", cmd["mpc"]
    assert calls == rec["mpc_calls"]
    stats = c.stats()
    assert stats["ticks"] == len(rec["t"]) and stats["mpc_calls"] == calls
    report = c.last_report()
    assert {"status", "iterations", "solve_time_s", "timing"} <= set(report)


def test_info_is_the_hello_line():
    c = tompc.Controller("obstacle-avoidance", run=4)
    info = c.info
    assert info["protocol"] == "tompc-control/1"
    assert len(info["joints"]) == 7 and info["plant_dt"] > 0
    assert info["obstacles"][0]["shape"] == "sphere"
    assert c.last_report() is None


def test_default_run_and_scenario_list():
    names = [n for n, _, _ in tompc.list_scenarios()]
    assert "obstacle-avoidance" in names
    c = tompc.Controller("obstacle-avoidance")
    assert c.info["run"] == 0 or c.info["method"] in ("fddp-barrier", "oampc", "tompc")


def test_from_file(repo):
    c = tompc.Controller(file=repo / "configs" / "scenarios" / "obstacle-avoidance.toml", run=4)
    assert c.info["scenario"] == "obstacle-avoidance"


def test_a_file_of_another_robot_is_served_on_that_robot(repo):
    c = tompc.Controller(
        file=repo / "configs" / "scenarios" / "ur5e-obstacle-avoidance.toml", run=4
    )
    info = c.info
    assert info["robot"] == "ur5e" and info["tool_frame"] == "tool0"
    assert len(info["joints"]) == 6 and len(info["q_lower"]) == 6
    tau = c.tick(0.0, info["q0"], [0.0] * 6)
    assert len(tau) == 6 and all(abs(t) <= m for t, m in zip(tau, info["tau_max"]))
    with pytest.raises(tompc.InputError):
        c.tick(0.001, [0.0] * 7, [0.0] * 7)  # a Panda's state on the UR5e


def test_hold_after_a_bad_input_and_the_loop_goes_on():
    c = tompc.Controller("obstacle-avoidance", run=4)
    q0, v0 = np.array(c.info["q0"]), np.zeros(7)
    c.tick(0.0, q0, v0)
    with pytest.raises(tompc.InputError, match="not after"):
        c.tick(0.0, q0, v0)
    tau = c.hold()
    assert np.all(np.isfinite(tau)) and c.command()["holding"]
    c.tick(0.001, q0, v0)
    assert c.stats()["rejected_inputs"] == 1


def test_run_scenario_summary(tmp_path):
    rows = tompc.run_scenario("obstacle-avoidance", duration=0.1, out_dir=tmp_path)
    assert len(rows) >= 1 and all("mpc_calls" in r for r in rows)
    assert (tmp_path / "summary.json").exists()


def test_replay_page_of_a_scenario_log(tmp_path):
    tompc.run_scenario("obstacle-avoidance", duration=0.1, out_dir=tmp_path)
    page = tompc.replay(tmp_path / "replay.json", out=tmp_path / "again.html")
    assert page == str(tmp_path / "again.html")
    assert (tmp_path / "again.html").read_text() == (tmp_path / "replay.html").read_text()
    (tmp_path / "bad.json").write_text('{"format": "tompc-replay/0", "scenario": "x", "runs": []}')
    with pytest.raises(tompc.InputError, match="format"):
        tompc.replay(tmp_path / "bad.json")


def test_measured_obstacles_replace_the_scenario_motion(rust_values):
    rec = rust_values["closed_loop"]
    same = tompc.Controller(rec["scenario"], run=rec["run"])
    moved = tompc.Controller(rec["scenario"], run=rec["run"])
    ball = np.array([o["position"] for o in same.info["obstacles"]])
    differs = False
    for t, q, v, tau in list(zip(rec["t"], rec["q"], rec["v"], rec["tau"]))[:120]:
        a = same.tick(t, q, v, obstacles=ball)  # where the scenario has it: same torques
        assert np.abs(a - np.array(tau)).max() <= 1e-12
        b = moved.tick(t, q, v, obstacles=ball + [0.0, -0.1, 0.0])
        differs |= bool(np.abs(b - a).max() > 1e-6)
    assert differs, "a ball 10 cm closer should change the plan"


def test_command_dict():
    c = tompc.Controller("obstacle-avoidance", run=4)
    q0 = np.array(c.info["q0"])
    tau = c.tick(0.0, q0, np.zeros(7))
    cmd = c.command()
    assert set(cmd) == {
        "t", "tau", "tau_mpc", "tau_pd", "q_des", "v_des", "holding", "plan_age_s", "mpc_rate_hz", "mpc"
    }
    np.testing.assert_array_equal(cmd["tau"], tau)
    np.testing.assert_allclose(cmd["tau"], np.clip(cmd["tau_mpc"] + cmd["tau_pd"], -np.array(c.info["tau_max"]), c.info["tau_max"]), atol=1e-12)
    assert cmd["mpc"] is not None and not cmd["holding"]
    c.tick(0.001, q0, np.zeros(7))
    assert c.command()["mpc"] is None and c.last_report() is not None


def test_realtime_controller_answers_at_once_and_reports_plan_ages():
    import time

    c = tompc.Controller("obstacle-avoidance", run=4, realtime=True, mpc_period=0.01)
    info = c.info
    assert info["execution"] == "realtime" and info["mpc_period"] == 0.01
    q, v = np.array(info["q0"]), np.zeros(7)
    arrived = []
    for k in range(200):
        tau = c.tick(k * 1e-3, q, v)
        assert np.isfinite(tau).all()
        cmd = c.command()
        assert cmd["plan_age_s"] is not None
        if cmd["mpc"] is not None:
            assert cmd["mpc"]["status"] != "refused"
            assert cmd["mpc"]["state_t"] <= k * 1e-3 + 1e-12
            arrived.append(cmd["mpc"]["state_t"])
        time.sleep(2e-4)
    assert arrived[0] == 0.0 and len(arrived) >= 3
    c.close()
    stats = c.stats()
    assert stats["ticks"] == 200 and stats["mpc_rate_hz"] > 0
    assert stats["mpc_calls"] >= len(arrived) and stats["refused_calls"] == 0


def test_bad_realtime_settings_raise_input_error():
    with pytest.raises(tompc.InputError):
        tompc.Controller("obstacle-avoidance", run=4, mpc_period=1e-4)
    with pytest.raises(tompc.InputError):
        tompc.Controller("obstacle-avoidance", run=4, realtime=True, deadline=-1.0)
