"""`cmrobot move`: the JSON document of a move, its torques checked at rest, bad input."""

from __future__ import annotations

import json

import numpy as np

import cmrobot
from cmrobot.cli.main import main
from cmrobot.motion import static_torques
from cmrobot.rigid.payload import Payload

MOVE = ["move", "--config", "D", "--host", "--from-theta", "0,0,30,-20", "--to-theta", "60,30,60,30"]


def test_move_json_holds_the_sampled_move_and_its_torques(capsys):
    assert main([*MOVE, "--payload-kg", "12", "--rate-hz", "500", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    n = len(doc["t_s"])
    for key in ("theta_rad", "theta_dot_rad_s", "theta_ddot_rad_s2", "torque_nm"):
        assert np.asarray(doc[key]).shape == (n, 4), key
    np.testing.assert_allclose(doc["t_s"][-1], doc["duration_s"], rtol=1e-15)
    np.testing.assert_allclose(np.diff(doc["t_s"][:-1]), 1 / 500, rtol=1e-9)
    assert doc["payload_kg"] == 12.0
    # D's motor angles of the host poses: theta3 = thetaA3 + theta2, theta4 = thetaA4 / 2
    np.testing.assert_allclose(doc["to_theta_deg"], [60, 30, 90, 15], atol=1e-12)
    np.testing.assert_allclose(doc["to_host_theta_deg"], [60, 30, 60, 30], atol=1e-12)
    # at rest on the target the torques hold the pose against gravity: the same as G^T g(q)
    # of a robot loaded separately (the document keeps 17 digits; 1e-9 N m is round-off)
    robot = cmrobot.load("D", payload=Payload(12.0))
    end = robot.solve(np.radians([60, 30, 60, 30]), host=True)
    np.testing.assert_allclose(doc["torque_nm"][-1], static_torques(robot, end), atol=1e-9)
    assert set(doc["motors"]) == {"M1", "M2", "M3", "M4"}
    m1 = doc["motors"]["M1"]
    np.testing.assert_allclose(m1["joint_peak_torque_nm"], np.abs(np.asarray(doc["torque_nm"])[:, 0]).max(), rtol=1e-15)
    assert m1["peak_torque_nm"] == 19.1 and m1["within_ratings"] is True
    residual = doc["residual"]
    # the document says what was computed: modes along the path (it said "beam model at the end
    # pose", the engine that was replaced), as many sets as the residual block counts
    assert residual["mode_sets"] > 2 and f"modes along the path ({residual['mode_sets']} sets" in doc["flexible_model"]
    assert "at the end pose" not in doc["flexible_model"]
    assert residual["tolerance_m"] == 1e-4 and residual["peak_m"] > 0 and residual["settle_s"] >= 0
    t_flex, deflection = np.asarray(doc["deflection_t_s"]), np.asarray(doc["a13_deflection_m"])
    assert deflection.shape == (t_flex.size, 3) and t_flex[-1] > doc["duration_s"]
    after = np.linalg.norm(deflection[t_flex > doc["duration_s"]], axis=1)
    # the peak residual is the envelope's maximum (the modulus of the complex modal sum): never
    # below the sampled ring, and within 10 % of it for a ring carried by the two lowest modes
    assert after.max() <= residual["peak_m"] * (1 + 1e-12)
    np.testing.assert_allclose(after.max(), residual["peak_m"], rtol=0.1)
    # settled: every sample later than settle_s after the move is within the tolerance
    assert np.all(after[t_flex[t_flex > doc["duration_s"]] > doc["duration_s"] + residual["settle_s"]] <= 1e-4)


def test_move_text_summary_and_bad_input(capsys):
    assert main([*MOVE, "--rate-hz", "200"]) == 0
    out = capsys.readouterr().out
    assert "M2" in out and "settles to +-0.1 mm" in out
    # undamped, the ring never decays: the summary says so (was a TypeError traceback on settle_s None)
    assert main([*MOVE, "--rate-hz", "100", "--alpha", "0", "--beta", "0"]) == 0
    assert "does NOT settle to +-0.1 mm in the 30 s the record runs after the move" in capsys.readouterr().out
    assert main([*MOVE, "--rate-hz", "200", "--rigid-only", "--json"]) == 0
    assert "residual" not in json.loads(capsys.readouterr().out)
    # a move to where the arm already is: one sample at rest, holding torques, no response
    assert main(["move", "--config", "D", "--host", "--from-theta", "0,10,40,0", "--to-theta", "0,10,40,0", "--json"]) == 0
    still = json.loads(capsys.readouterr().out)
    assert still["t_s"] == [0.0] and still["duration_s"] == 0.0 and "residual" not in still
    assert main([*MOVE, "--payload-kg", "35", "--json"]) == 2
    assert "rated_payload_kg = 20 kg" in capsys.readouterr().err
    assert main(["move", "--config", "D", "--host", "--from-theta", "0,0,30,0", "--to-theta", "0,40,30,0", "--json"]) == 2
    err = capsys.readouterr().err
    assert "host theta2 = 40.0000 deg not in [-7.49, 37.40] deg" in err and "--to-theta '0,40,30,0'" in err
    # each end names its own option, the angle count too
    assert main(["move", "--config", "D", "--host", "--from-theta", "0,-9,30,0", "--to-theta", "0,10,30,0"]) == 2
    assert "--from-theta '0,-9,30,0'" in capsys.readouterr().err
    assert main(["move", "--config", "D", "--from-theta", "0,10", "--to-theta", "0,10,40,0"]) == 2
    assert "--from-theta '0,10' has 2 values" in capsys.readouterr().err
    # a value that starts with a minus sign is a value, not an option: a negative base yaw, a
    # negative offset, a negative coefficient (each was "expected one argument")
    assert main(["move", "--config", "D", "--host", "--from-theta", "-10,0,30,-20", "--to-theta", "10,5,35,0", "--rate-hz", "100",
                 "--rigid-only", "--payload-kg", "10", "--payload-offset-m", "-0.05,0,-0.2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(doc["from_host_theta_deg"], [-10.0, 0.0, 30.0, -20.0], atol=1e-12)  # deg -> rad -> deg
    assert doc["payload"]["offset_m"] == [-0.05, 0.0, -0.2]
    assert main([*MOVE, "--beta", "-1e-3"]) == 2
    assert "Rayleigh beta_s must be a finite number >= 0 s" in capsys.readouterr().err
    assert main([*MOVE, "--set", "joint2_max_jerk_rad_s3=0", "--json"]) == 2
    assert "joint2_max_jerk_rad_s3" in capsys.readouterr().err
