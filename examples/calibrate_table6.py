"""The paper's calibration procedure on our model: configuration D against Table 6, the
factors then applied to A-C.

Table 6 gives, for D, the maximum residual amplitude of A13 in Y and Z from three
sources: an Adams simulation (0.496, 1.370 mm), the paper's calibrated beam model
("theory", 0.451, 1.198 mm) and the high-speed-camera experiment (0.553, 1.664 mm). We
calibrate to the **experiment** column: it is the only measurement; the other two are
models (the "theory" column is the paper's own calibrated model, which misses the
experiment by 18 % in Y and 28 % in Z). The paper states no uncertainty; we take
+-0.05 mm on both (sub-pixel tracking of a marker over a field of ~0.5 m), and the pose
of the comparison in docs/results.md (host angles 0, 10, 40, 0 deg; the paper's is not given).

Steps (run ``python examples/calibrate_table6.py``; tests import :func:`run`):

1. What two amplitudes can determine: the paper's free set (fIy, fIz, fA, fJ), and the
   four parameters that set the amplitudes (fIy, fA, reducer stiffness, pulse duration).
2. One free parameter at a time (the others at their defaults), each a well-posed
   calibration: how far each gets, and whether it meets both targets.
3. Each one-parameter calibration that converged applied to A-C (the paper's procedure),
   flagged when it misses a target by more than two uncertainties: amplitudes, periods and
   attenuation of A-D (two calibrations that fit D alike need not predict A-C alike: that
   is what "undetermined" means in practice).
4. The paper's own factors on our D, and the Y/Z ratio over the factors and the poses:
   the ratio moves far more with the pose than with the factors, which is why two
   amplitudes at one pose determine little more than one combination.
"""

from __future__ import annotations

import numpy as np

import cmrobot
from cmrobot.dynamics.calibration import calibrate, identifiability_at
from cmrobot.dynamics.targets import MetricTarget
from cmrobot.dynamics.vibration import Excitation, simulate_vibration

#: Table 6, max |Y| and max |Z| of A13 for configuration D [mm].
TABLE6_MM = {"simulation": (0.496, 1.370), "theory": (0.451, 1.198), "experiment": (0.553, 1.664)}
#: The paper's fitted factors for D (Section VI.B).
PAPER_FACTORS = {"fIy": 0.009, "fIz": 0.008, "fA": 2.2, "fJ": 0.017}
#: Assumed 1-sigma uncertainty of the measured amplitudes [mm] (the paper gives none).
UNCERTAINTY_MM = 0.05
HOST_DEG = (0.0, 10.0, 40.0, 0.0)
CANDIDATES = ("fIy", "fA", "reducer_stiffness_nm_per_rad", "pulse_s")


def table6_targets(column: str = "experiment", uncertainty_mm: float = UNCERTAINTY_MM) -> list[MetricTarget]:
    """The two amplitudes of a Table 6 column as metric targets."""
    y_mm, z_mm = TABLE6_MM[column]
    return [MetricTarget("max_y", y_mm, "mm", uncertainty_mm), MetricTarget("max_z", z_mm, "mm", uncertainty_mm)]


def _metrics(result) -> dict:
    m = result.metrics
    return {"max_y_mm": 1e3 * m["y"].max_amplitude_m, "max_z_mm": 1e3 * m["z"].max_amplitude_m,
            "period_z_s": m["z"].dominant_period_s, "attenuation_z_s": m["z"].attenuation_time_s if m["z"].settled else None,
            "first_frequency_hz": float(result.frequencies_hz[0])}


def run(*, candidates=CANDIDATES, compare_configs=("A", "B", "C", "D"), progress: bool | None = False) -> dict:
    """Every number of the procedure (see the module docstring)."""
    robots = {c: cmrobot.load(c) for c in sorted(set(compare_configs) | {"D"})}
    poses = {c: r.solve(np.radians(HOST_DEG), host=True) for c, r in robots.items()}
    robot, pose = robots["D"], poses["D"]
    targets = table6_targets()
    out = {"targets_mm": TABLE6_MM["experiment"], "uncertainty_mm": UNCERTAINTY_MM, "host_deg": HOST_DEG}
    # 1. identifiability without fitting
    paper_set = identifiability_at(robot, pose, targets=targets, free=tuple(PAPER_FACTORS))
    amplitude_set = identifiability_at(robot, pose, targets=targets, free=CANDIDATES)
    out["identifiability"] = {"paper_set": paper_set.to_dict(), "amplitude_set": amplitude_set.to_dict()}
    # 2. one free parameter at a time
    single = {}
    for name in candidates:
        result = calibrate(robot, pose, targets=targets, free=(name,), progress=progress)
        single[name] = {"value": result.values[name], "start": result.start[name],
                        "max_y_mm": 1e3 * result.achieved["max_y"], "max_z_mm": 1e3 * result.achieved["max_z"],
                        "misses": result.misses, "relative_std": float(result.identifiability.relative_std[0]),
                        "converged": result.converged, "poor_fit": result.poor_fit, "warnings": list(result.warnings),
                        "evaluations": result.evaluations, "elapsed_s": result.elapsed_s}
    out["single"] = single
    # 3. every calibration that converged, applied to A-D (poor fits flagged in the report)
    out["uncalibrated"] = {c: _metrics(simulate_vibration(robots[c], poses[c], dt_s=2e-4, t_end_s=8.0)) for c in compare_configs}
    out["applied"] = {}
    for name, s in single.items():
        if not s["converged"]:
            continue
        if name == "reducer_stiffness_nm_per_rad":
            keyword = {"reducer_stiffness_nm_per_rad": s["value"]}
        elif name == "pulse_s":  # a step that divides the pulse, as the calibration's own (the samples see it whole)
            keyword = {"excitation": Excitation(duration_s=s["value"]), "dt_s": s["value"] / max(1, round(s["value"] / 2e-4))}
        else:
            keyword = {"factors": {name: s["value"]}}
        keyword = {"dt_s": 2e-4} | keyword
        out["applied"][name] = {c: _metrics(simulate_vibration(robots[c], poses[c], t_end_s=8.0, **keyword))
                                for c in compare_configs}
    # 4. the paper's factors on our D; the Y/Z ratio over factors and poses
    out["paper_factors_on_D"] = _metrics(simulate_vibration(robot, pose, dt_s=2e-4, t_end_s=4.0, factors=PAPER_FACTORS))
    ratios = []
    for f_iy in (0.05, 0.3, 1.0, 3.0):
        for f_a in (0.3, 1.0, 3.0):
            r = simulate_vibration(robot, pose, dt_s=2e-4, t_end_s=1.0, factors={"fIy": f_iy, "fA": f_a},
                                   extend_record=False)  # amplitudes only: 1 s holds the peaks
            ratios.append(r.metrics["y"].max_amplitude_m / r.metrics["z"].max_amplitude_m)
    out["yz_ratio_over_factors"] = (float(min(ratios)), float(max(ratios)))
    pose_ratios = []
    for theta2 in (-7.49, 15.0, 37.4):
        for theta3 in (18.03, 44.0, 70.0):
            p = robot.solve(np.radians([0.0, theta2, theta3, 0.0]), host=True)
            r = simulate_vibration(robot, p, dt_s=2e-4, t_end_s=1.0, extend_record=False)  # amplitudes only
            pose_ratios.append(r.metrics["y"].max_amplitude_m / r.metrics["z"].max_amplitude_m)
    out["yz_ratio_over_poses"] = (float(min(pose_ratios)), float(max(pose_ratios)))
    out["yz_ratio_experiment"] = TABLE6_MM["experiment"][0] / TABLE6_MM["experiment"][1]
    return out


def report(numbers: dict) -> str:
    """The numbers as Markdown."""
    lines = [f"Targets (Table 6, experiment): max |Y| {numbers['targets_mm'][0]} mm, max |Z| {numbers['targets_mm'][1]} mm, "
             f"+-{numbers['uncertainty_mm']} mm; D at host angles {numbers['host_deg']} deg.", ""]
    for key, label in (("paper_set", "the paper's set fIy, fIz, fA, fJ"), ("amplitude_set", "fIy, fA, reducer stiffness, pulse")):
        ident = numbers["identifiability"][key]
        lines.append(f"* {label}: singular values {', '.join(f'{s:.3g}' for s in ident['singular_values'])}; "
                     f"undetermined: {', '.join(ident['undetermined']) or 'none'}")
        lines += [f"  * {finding}" for finding in ident["findings"]]
    lines += ["", "| free (alone) | value | max \\|Y\\| [mm] | max \\|Z\\| [mm] | misses [uncertainties] | 1-sigma | verdict |",
              "|---|---:|---:|---:|---|---:|---|"]
    for name, s in numbers["single"].items():
        verdict = ("poor fit" if s["poor_fit"] else "meets both") + ("" if s["converged"] else ", not converged")
        if s["warnings"]:
            verdict += ", on a bound"
        misses = ", ".join(f"{k} {v:+.2f}" for k, v in s["misses"].items())
        lines.append(f"| {name} | {s['value']:.4g} (from {s['start']:.4g}) | {s['max_y_mm']:.3f} | {s['max_z_mm']:.3f} | {misses} | "
                     f"{100 * s['relative_std']:.2g} % | {verdict} |")
    for name, applied in numbers["applied"].items():
        fit = "a poor fit on D" if numbers["single"][name]["poor_fit"] else "meets both targets on D"
        lines += ["", f"{name} = {numbers['single'][name]['value']:.4g} ({fit}) applied to every configuration "
                  "(uncalibrated in brackets):", "",
                  "| config | max \\|Y\\| [mm] | max \\|Z\\| [mm] | Z period [s] | Z attenuation [s] | first natural frequency [Hz] |", "|---|---:|---:|---:|---:|---:|"]
        for c, m in applied.items():
            u = numbers["uncalibrated"][c]
            att = "n/a" if m["attenuation_z_s"] is None else f"{m['attenuation_z_s']:.2f}"
            att0 = "n/a" if u["attenuation_z_s"] is None else f"{u['attenuation_z_s']:.2f}"
            lines.append(f"| {c} | {m['max_y_mm']:.3f} ({u['max_y_mm']:.3f}) | {m['max_z_mm']:.3f} ({u['max_z_mm']:.3f}) | "
                         f"{m['period_z_s']:.3f} ({u['period_z_s']:.3f}) | {att} ({att0}) | {m['first_frequency_hz']:.2f} ({u['first_frequency_hz']:.2f}) |")
    p = numbers["paper_factors_on_D"]
    lines += ["", f"The paper's factors on our D: max |Y| {p['max_y_mm']:.3f} mm, max |Z| {p['max_z_mm']:.3f} mm, Z period "
              f"{p['period_z_s']:.3f} s, first frequency {p['first_frequency_hz']:.2f} Hz.",
              f"Y/Z: experiment {numbers['yz_ratio_experiment']:.3f}; our D over fIy 0.05-3 x fA 0.3-3: "
              f"{numbers['yz_ratio_over_factors'][0]:.3f}-{numbers['yz_ratio_over_factors'][1]:.3f}; over the workspace "
              f"(defaults): {numbers['yz_ratio_over_poses'][0]:.3f}-{numbers['yz_ratio_over_poses'][1]:.3f}."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(report(run(progress=None)))  # bars only on a terminal
