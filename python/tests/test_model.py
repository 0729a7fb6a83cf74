"""The multibody kernels from Python against Pinocchio's values (the fixtures the Rust tests
use, to the same 1e-9) and against the Rust side's own values (to 1e-12)."""

import numpy as np
import pytest

import tompc

PINOCCHIO_TOL = 1e-9
RUST_TOL = 1e-12


def close(ours, theirs, tol, what):
    ours, theirs = np.asarray(ours), np.asarray(theirs, dtype=float)
    assert ours.shape == theirs.shape, what
    scale = max(1.0, float(np.abs(theirs).max()))
    err = float(np.abs(ours - theirs).max())
    assert err <= tol * scale, f"{what}: max error {err:.3e}"


def check_dynamics(model, q, v, a, tau, ref, tol, tag):
    """The dynamics kernels and their derivatives at one sample against `ref` (the Pinocchio
    fixtures and the Rust values use the same keys)."""
    close(model.rnea(q, v, a), ref["rnea"], tol, tag + " rnea")
    close(model.nonlinear_effects(q, v), ref["nle"], tol, tag + " nle")
    close(model.generalized_gravity(q), ref["gravity"], tol, tag + " g")
    close(model.crba(q), ref["crba"], tol, tag + " crba")
    close(model.aba(q, v, tau), ref["aba"], tol, tag + " aba")
    close(model.compute_minverse(q), ref["minv"], tol, tag + " minv")
    dq, dv = model.rnea_derivatives(q, v, a)
    close(dq, ref["drnea_dq"], tol, tag + " drnea_dq")
    close(dv, ref["drnea_dv"], tol, tag + " drnea_dv")
    ddq, ddv, minv = model.aba_derivatives(q, v, tau)
    close(ddq, ref["daba_dq"], tol, tag + " daba_dq")
    close(ddv, ref["daba_dv"], tol, tag + " daba_dv")
    close(minv, ref["minv"], tol, tag + " minv (aba_derivatives)")


def test_panda_urdf_matches_pinocchio(repo, pinocchio_panda):
    model = tompc.Model.from_urdf(repo / "problems" / "assets" / "panda.urdf")
    assert model.nq == model.nv == pinocchio_panda["nq"]
    for k, s in enumerate(pinocchio_panda["samples"]):
        q, v, tau, a = s["q"], s["v"], s["tau"], s["a"]
        tag = f"sample {k}"
        check_dynamics(model, q, v, a, tau, s, PINOCCHIO_TOL, tag)
        for name, f in s["frames"].items():
            x = model.frame_placement(q, name)
            close(x[:3, :3], f["rotation"], PINOCCHIO_TOL, f"{tag} {name} rotation")
            close(x[:3, 3], f["translation"], PINOCCHIO_TOL, f"{tag} {name} translation")
            np.testing.assert_array_equal(x[3], [0, 0, 0, 1])
            for key, ref in [
                ("jacobian_world", "world"),
                ("jacobian_local", "local"),
                ("jacobian_lwa", "local_world_aligned"),
            ]:
                j = model.frame_jacobian(q, name, ref)
                close(j, f[key], PINOCCHIO_TOL, f"{tag} {name} {key}")


def test_kernels_equal_the_rust_values(panda, rust_values):
    for k, s in enumerate(rust_values["kernels"]):
        q, v, a, tau = (np.array(s[x]) for x in ("q", "v", "a", "tau"))
        tag = f"sample {k}"
        check_dynamics(panda, q, v, a, tau, s, RUST_TOL, tag)
        close(panda.frame_placement(q, "panda_hand"), s["hand_placement"], RUST_TOL, tag)
        close(panda.frame_jacobian(q, "panda_hand"), s["hand_jacobian_lwa"], RUST_TOL, tag)
        ball = tompc.Obstacle.sphere(s["ball"]["radius"], s["ball"]["position"], name="ball")
        d = panda.distances(q, [ball])
        close(d["distance"], s["distance"], RUST_TOL, tag + " distance")
        close(d["jacobian"], s["distance_jacobian"], RUST_TOL, tag + " distance jacobian")
        assert len(d["pairs"]) == len(s["distance"])
        assert all(other == "ball" for _, other in d["pairs"])


def test_kernels_agree_with_each_other(panda):
    rng = np.random.default_rng(7)
    q, v, tau = rng.uniform(-1, 1, (3, panda.nv))
    ddq = panda.aba(q, v, tau)
    close(panda.rnea(q, v, ddq), tau, 1e-10, "rnea(aba(tau)) = tau")
    m = panda.crba(q)
    close(m @ panda.compute_minverse(q), np.eye(panda.nv), 1e-10, "M M^-1 = I")
    close(panda.rnea(q, v, np.zeros(7)), panda.nonlinear_effects(q, v), 1e-12, "nle")
    # the distance Jacobian against a central difference
    ball = tompc.Obstacle.sphere(0.05, [0.45, 0.2, 0.5])
    d = panda.distances(q, [ball])
    h = 1e-6
    for i in range(panda.nv):
        e = np.zeros(panda.nv)
        e[i] = h
        fd = (panda.distances(q + e, [ball])["distance"] - panda.distances(q - e, [ball])["distance"]) / (2 * h)
        close(d["jacobian"][:, i], fd, 1e-5, f"distance jacobian column {i}")
    # placements of every frame agree with the single-frame call
    xs = panda.frame_placements(q)
    assert xs.shape == (len(panda.frame_names), 4, 4)
    hand = panda.frame_id("panda_hand")
    close(xs[hand], panda.frame_placement(q, hand), 0.0, "frame_placements")


def test_inputs_are_borrowed_or_converted(panda):
    q = np.zeros(7)
    # lists, int arrays and strided views are accepted and give the same answer
    ref = panda.generalized_gravity(q)
    close(panda.generalized_gravity([0] * 7), ref, 0.0, "list")
    close(panda.generalized_gravity(np.zeros(7, dtype=int)), ref, 0.0, "ints")
    close(panda.generalized_gravity(np.zeros(14)[::2]), ref, 0.0, "strided view")
    assert panda.nv == 7 and len(panda.joint_names) == 7
    assert "panda_hand" in panda.frame_names and panda.total_mass > 0


def test_external_wrench_enters_rnea_as_jt_f(panda):
    q, v, a = np.full(7, 0.1), np.zeros(7), np.zeros(7)
    f = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    j = panda.frame_jacobian(q, "panda_hand", "local_world_aligned")
    tau = panda.rnea(q, v, a, fext=[("panda_hand", f, "local_world_aligned")])
    close(tau, panda.rnea(q, v, a) - j.T @ f, 1e-10, "tau = rnea - J^T F")


def test_self_collision_pairs_and_frame_indices(panda):
    q = np.zeros(7)
    d = panda.distances(q, [], self_collision=True)
    n = len(d["pairs"])
    assert n > 0 and d["jacobian"].shape == (n, 7) and d["normal"].shape == (n, 3)
    names = set(panda.geometry_names)
    assert all(a in names and b in names for a, b in d["pairs"])
    hand = panda.frame_id("panda_hand")
    close(panda.frame_jacobian(q, hand), panda.frame_jacobian(q, "panda_hand"), 0.0, "by index")
