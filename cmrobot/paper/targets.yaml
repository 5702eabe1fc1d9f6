# The published figures cmrobot is compared with: the one place they are typed in.
# Read with cmrobot.paper.load_targets(). Units: kg m^2 (inertia), % (a change or a ratio;
# its band is in percentage points), mm (amplitudes), 1 (dimensionless factors).
#
# Every target: name, group, value, unit, comparison, band, citation; optional fields say
# what it measures (config, quantity, statistic, baseline, method) and whether the paper
# is consistent about it (inconsistency: the name of an entry of `inconsistencies`).
#   comparison: within_band -- |model - value| <= band half-width (band: relative, a
#                              fraction of |value|, or absolute, in the target's unit);
#               reference   -- reported beside ours without a verdict (no band).
# Bands (our choice, the paper gives none): 10 % on a figure read off a plot (the range
# ends of Figures 8-11 are whole kg m^2 read from colour maps); 3 points (Jx) / 5 points
# (Jz) on the Table-5 changes (the changes implied by the range ends differ from the
# printed ones by up to 1.1 points for the consistent ones); for Table 6, the paper's own
# spread between its models and its experiment in that direction.

sources:
  paper:
    description: >-
      The CM palletizing robot, configurations A-D: moment of inertia (Section V) and
      residual vibration (Sections IV, VI). Figures and Tables 1-6 were lost in the text
      extraction; their numbers survive in the text. The text (no title or authors in it)
      is not distributed with cmrobot: every number used is quoted in this file.
  companion:
    doi: 10.1177/1729881420954043
    description: >-
      Int. J. Adv. Robot. Syst. (2020): a related study of the same A-D family (natural
      frequencies).

targets:
  # -- Figures 8-11: range of the moment of inertia over the workspace ---------------------
  - {name: inertia_range.A.Jx.min, group: inertia_range, config: A, quantity: Jx, statistic: min, value: 65.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 8", quote: "the variation range is [65 kg·m2, 90 kg·m2]"}}
  - {name: inertia_range.A.Jx.max, group: inertia_range, config: A, quantity: Jx, statistic: max, value: 90.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 8", quote: "the variation range is [65 kg·m2, 90 kg·m2]"}}
  - {name: inertia_range.A.Jz.min, group: inertia_range, config: A, quantity: Jz, statistic: min, value: 20.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 8", quote: "with a variation range of [20 kg· m2, 30 kg· m2]"}}
  - {name: inertia_range.A.Jz.max, group: inertia_range, config: A, quantity: Jz, statistic: max, value: 30.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 8", quote: "with a variation range of [20 kg· m2, 30 kg· m2]"}}
  - {name: inertia_range.B.Jx.min, group: inertia_range, config: B, quantity: Jx, statistic: min, value: 66.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 9", quote: "the variation range is [66 kg· m2, 82 kg· m2]"}}
  - {name: inertia_range.B.Jx.max, group: inertia_range, config: B, quantity: Jx, statistic: max, value: 82.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 9", quote: "the variation range is [66 kg· m2, 82 kg· m2]"}}
  - {name: inertia_range.B.Jz.min, group: inertia_range, config: B, quantity: Jz, statistic: min, value: 14.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 9", quote: "the variation range is [14 kg·m2, 24 kg· m2]"}}
  - {name: inertia_range.B.Jz.max, group: inertia_range, config: B, quantity: Jz, statistic: max, value: 24.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 9", quote: "the variation range is [14 kg·m2, 24 kg· m2]"}}
  - {name: inertia_range.C.Jx.min, group: inertia_range, config: C, quantity: Jx, statistic: min, value: 71.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 10", quote: "the variation range is [71 kg· m2, 81 kg·m2]"}}
  - {name: inertia_range.C.Jx.max, group: inertia_range, config: C, quantity: Jx, statistic: max, value: 81.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 10", quote: "the variation range is [71 kg· m2, 81 kg·m2]"}}
  - {name: inertia_range.C.Jz.min, group: inertia_range, config: C, quantity: Jz, statistic: min, value: 8.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10}, limit: c_jz_above_b,
     citation: {source: paper, where: "Section V.B, Figure 10", quote: "the variation range is [8 kg·m2, 26 kg·m2]"}}
  - {name: inertia_range.C.Jz.max, group: inertia_range, config: C, quantity: Jz, statistic: max, value: 26.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 10", quote: "the variation range is [8 kg·m2, 26 kg·m2]"}}
  - {name: inertia_range.D.Jx.min, group: inertia_range, config: D, quantity: Jx, statistic: min, value: 73.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 11", quote: "the variation range is [73kg·m2, 78kg·m2]"}}
  - {name: inertia_range.D.Jx.max, group: inertia_range, config: D, quantity: Jx, statistic: max, value: 78.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 11", quote: "the variation range is [73kg·m2, 78kg·m2]"}}
  - {name: inertia_range.D.Jz.min, group: inertia_range, config: D, quantity: Jz, statistic: min, value: 11.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 11", quote: "the variation range is [11 kg·m2, 18 kg·m2]"}}
  - {name: inertia_range.D.Jz.max, group: inertia_range, config: D, quantity: Jz, statistic: max, value: 18.0, unit: kg m^2,
     comparison: within_band, band: {relative: 0.10},
     citation: {source: paper, where: "Section V.B, Figure 11", quote: "the variation range is [11 kg·m2, 18 kg·m2]"}}

  # -- Table 5: change of D relative to A over the workspace [%] ----------------------------
  - {name: inertia_change.D.Jx.mean, group: inertia_change, config: D, baseline: A, quantity: Jx, statistic: mean, value: -5.13, unit: "%",
     comparison: within_band, band: {absolute: 3.0},
     citation: {source: paper, where: "Section V.B (Table 5) and Section VII.A (1)", quote: "the average value of the x-axis moment of inertia of configuration D decreases by 5.13%"}}
  - {name: inertia_change.D.Jx.max, group: inertia_change, config: D, baseline: A, quantity: Jx, statistic: max, value: -21.03, unit: "%",
     comparison: within_band, band: {absolute: 3.0}, inconsistency: table5_jx_max,
     citation: {source: paper, where: "Section V.B (Table 5) and Section VII.A (1)", quote: "the maximum value decreases by 21.03%"}}
  - {name: inertia_change.D.Jx.min, group: inertia_change, config: D, baseline: A, quantity: Jx, statistic: min, value: 13.45, unit: "%",
     comparison: within_band, band: {absolute: 3.0},
     citation: {source: paper, where: "Section V.B (Table 5)", quote: "the minimum value increases by 13.45%"}}
  - {name: inertia_change.D.Jz.mean, group: inertia_change, config: D, baseline: A, quantity: Jz, statistic: mean, value: -43.89, unit: "%",
     comparison: within_band, band: {absolute: 5.0},
     citation: {source: paper, where: "Section V.B (Table 5) and Section VII.A (1)", quote: "about the Z axis decreased by 43.89%, 39.68% and 45.5%"}}
  - {name: inertia_change.D.Jz.max, group: inertia_change, config: D, baseline: A, quantity: Jz, statistic: max, value: -39.68, unit: "%",
     comparison: within_band, band: {absolute: 5.0},
     citation: {source: paper, where: "Section V.B (Table 5) and Section VII.A (1)", quote: "about the Z axis decreased by 43.89%, 39.68% and 45.5%"}}
  - {name: inertia_change.D.Jz.min, group: inertia_change, config: D, baseline: A, quantity: Jz, statistic: min, value: -45.5, unit: "%",
     comparison: within_band, band: {absolute: 5.0},
     citation: {source: paper, where: "Section V.B (Table 5)", quote: "about the Z axis decreased by 43.89%, 39.68% and 45.5%"}}

  # -- Table 6: residual vibration of D, maximum amplitude [mm] -----------------------------
  # band: the paper's own spread in that direction (Y: 0.553 - 0.451 = 0.102 mm; Z: 1.664 - 1.198 = 0.466 mm)
  - {name: residual_vibration.D.Y.simulation, group: residual_vibration, config: D, quantity: max_abs_y, method: simulation, value: 0.496, unit: mm,
     comparison: within_band, band: {absolute: 0.102},
     citation: {source: paper, where: "Section VI.B, Table 6 and Figure 13", quote: "the simulation analysis result is 0.496 mm"}}
  - {name: residual_vibration.D.Y.theory, group: residual_vibration, config: D, quantity: max_abs_y, method: theory, value: 0.451, unit: mm,
     comparison: within_band, band: {absolute: 0.102},
     citation: {source: paper, where: "Section VI.B, Table 6 and Figure 13", quote: "the calculated value of the theoretical model is 0.451 mm"}}
  - {name: residual_vibration.D.Y.experiment, group: residual_vibration, config: D, quantity: max_abs_y, method: experiment, value: 0.553, unit: mm,
     comparison: within_band, band: {absolute: 0.102},
     citation: {source: paper, where: "Section VI.B, Table 6 and Figure 13", quote: "the experimental measured value is 0.553 mm"}}
  - {name: residual_vibration.D.Z.simulation, group: residual_vibration, config: D, quantity: max_abs_z, method: simulation, value: 1.370, unit: mm,
     comparison: within_band, band: {absolute: 0.466},
     citation: {source: paper, where: "Section VI.B, Table 6 and Figure 13", quote: "the simulation analysis result is 1.370 mm"}}
  - {name: residual_vibration.D.Z.theory, group: residual_vibration, config: D, quantity: max_abs_z, method: theory, value: 1.198, unit: mm,
     comparison: within_band, band: {absolute: 0.466},
     citation: {source: paper, where: "Section VI.B, Table 6 and Figure 13", quote: "the calculated value of the theoretical model is 1.198mm"}}
  - {name: residual_vibration.D.Z.experiment, group: residual_vibration, config: D, quantity: max_abs_z, method: experiment, value: 1.664, unit: mm,
     comparison: within_band, band: {absolute: 0.466},
     citation: {source: paper, where: "Section VI.B, Table 6 and Figure 13", quote: "the experimental measured value is 1.664mm"}}

  # -- Section VI.B: the section factors the paper fitted to D (reported, not compared: they
  #    belong to the paper's lost geometry and stand in for compliance our reducer springs model)
  - {name: section_factor.D.fIy, group: section_factor, config: D, quantity: fIy, value: 0.009, unit: "1", comparison: reference,
     citation: {source: paper, where: "Section VI.B", quote: "fDIy = 0.009"}}
  - {name: section_factor.D.fIz, group: section_factor, config: D, quantity: fIz, value: 0.008, unit: "1", comparison: reference,
     citation: {source: paper, where: "Section VI.B", quote: "fDIz = 0.008"}}
  - {name: section_factor.D.fA, group: section_factor, config: D, quantity: fA, value: 2.2, unit: "1", comparison: reference,
     citation: {source: paper, where: "Section VI.B", quote: "fDA = 2.2"}}
  - {name: section_factor.D.fJ, group: section_factor, config: D, quantity: fJ, value: 0.017, unit: "1", comparison: reference,
     citation: {source: paper, where: "Section VI.B", quote: "fDJ = 0.017"}}

  # -- the companion study: first natural frequency of D relative to A ----------------------
  - {name: frequency_ratio.D.first, group: frequency_ratio, config: D, baseline: A, quantity: first_frequency, value: 135.94, unit: "%",
     comparison: within_band, band: {relative: 0.10},
     citation: {source: companion, where: "doi 10.1177/1729881420954043", quote: "first natural frequency of D at 135.94 % of A's"}}

claims:
  - name: vibration.Y_below_Z
    statement: The residual vibration of the end point is smaller along Y than along Z.
    measure: max |Y| < max |Z| at A13, configuration D (and each of A-C)
    citation: {source: paper, where: "Section VI.B, Figure 13 and Table 6", quote: "the Y direction is less than that in the Z direction"}
  - name: vibration.Z_amplitude_falls_A_to_D
    statement: From A to D the amplitude of the residual vibration along Z falls.
    measure: max |Z| of D < max |Z| of A (same pose, same load)
    citation: {source: paper, where: "Section VI.C, Figures 18b and 19b", quote: "the amplitude, period, and attenuation time of the residual vibration in the Z direction of configuration D of the CM robot are obviously suppressed"}
  - name: vibration.Z_period_falls_A_to_D
    statement: From A to D the period of the residual vibration along Z falls.
    measure: dominant Z period of D < that of A
    citation: {source: paper, where: "Section VI.C, Figures 18b and 19b", quote: "the amplitude, period, and attenuation time of the residual vibration in the Z direction of configuration D of the CM robot are obviously suppressed"}
  - name: vibration.Z_attenuation_falls_A_to_D
    statement: From A to D the attenuation time of the residual vibration along Z falls.
    measure: Z attenuation time of D < that of A
    citation: {source: paper, where: "Section VI.C, Figures 18b and 19b; Section VII.A", quote: "the attenuation time of the residual vibration becomes shorter"}
  - name: inertia.Jz_grows_with_reach
    statement: Jz grows as the end effector reaches farther (theta2 and theta3 decreasing).
    measure: Spearman rank correlation of Jz with the horizontal reach of A13 over the workspace > 0
    citation: {source: paper, where: "Section V.B, Figures 8-11", quote: "When the driving angles θA2 and θA3 of the CM robot gradually decrease, the end effector of the robot gradually reaches the farthest position of the workspace"}
  - name: inertia.Jx_grows_with_theta2_theta3
    statement: Jx grows as theta2 and theta3 increase.
    measure: Spearman rank correlation of Jx with theta2 and with host theta3 over the workspace > 0
    citation: {source: paper, where: "Section V.B, Figures 8 and 9", quote: "with an increasing driving angle θA2 and driving angle θA3, the moment of inertia of configuration A of the CM robot about the x-axis gradually increases"}
    inconsistency: d_jx_trend

inconsistencies:
  - name: table5_jx_max
    statement: >-
      Table 5's change of the Jx maximum, -21.03 %, contradicts Figures 8 and 11: A's
      maximum is 90 kg m^2, so D's maximum would be 90 x (1 - 0.2103) = 71.1 kg m^2, below
      D's minimum of 73 kg m^2 (Figure 11). The ranges imply 78 / 90 - 1 = -13.3 %.
    measure: "90 * (1 - 0.2103) = 71.07 < 73; 78 / 90 - 1 = -13.33 %"
    targets: [inertia_change.D.Jx.max]
    citation: {source: paper, where: "Section V.B, Figures 8 and 11, Table 5"}
  - name: d_jx_trend
    statement: >-
      The Jx trend is stated for A and B as growing with theta2 and theta3 (Figures 8, 9),
      but for D (Figure 11) as growing when theta2 and theta3 decrease; with the motors
      moved to the frame the arm's own mass still rises with theta2, so the A/B statement
      is the one measured.
    measure: the sign of the Spearman correlation of Jx with theta2 over D's workspace
    targets: []
    citation: {source: paper, where: "Section V.B, Figures 8, 9 and 11", quote: "with a decrease in driving angles θD2 and θD3, the moment of inertia of configuration D of the CM robot about the x-axis gradually increases"}

# What this project's layout (the paper's drawings are lost) cannot reproduce, with the
# measurement that shows it (tests/inertia/test_fitted_defaults.py).
limits:
  - name: c_jz_above_b
    statement: >-
      In this layout C is B plus chain C, which moves motor 2 from A2 straight down to C1
      on the turntable (same horizontal distance from the yaw axis) and adds the crank,
      coupler and bracket of chain C, each adding to Jz: at every pose C's Jz exceeds B's,
      for any parameter set. The paper has C's minimum (8) below B's (14), so C's Jz
      minimum cannot land in its band [7.2, 8.8] while B's lands in [12.6, 15.4].
    measure: min over the workspace of Jz_C - Jz_B > 0 at the same poses, for random parameter sets
    targets: [inertia_range.C.Jz.min]
