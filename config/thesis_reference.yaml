# Numbers the thesis reports for the Chapter 5 and 6 experiments, for traj-gen report.
# Source: the thesis "3D Turning Analysis Of A Bipedal Robot", by section, table and figure.
# Units: ms for durations (as in Tables 6.1/6.2), deg for angles, m/s^2 for rates.
# The tables' "Variance ... [ms]" rows are copied as printed; the thesis does not say whether
# they are variances (ms^2) or standard deviations (ms). Missing entries: the thesis gives none.
# The thesis does not state mu for Chapters 5-6 (only Chapter 4's 0.2 and 1.0).

experiments:
  # ---- Chapter 5 (steady state, acceleration, deceleration): no tables --------------------
  steady_0.5:
    source: "Section 5.2.1, Figure 5.4"
    gait_without_5_2: walk           # Figure 5.4, right column
    gait_with_5_2: run               # left column: "all the gaits ... had significant flight"
    note: "No durations are tabulated. Walking at 0.5 and 1.0 m/s without (5.2); with (5.2)
      all gaits had significant flight periods (Figure 5.4, left column)."
  steady_1.0:
    source: "Section 5.2.1, Figure 5.4"
    gait_without_5_2: walk
    gait_with_5_2: run
    note: "As steady_0.5."
  steady_2.0:
    source: "Section 5.2.1, Figure 5.4"
    gait_without_5_2: run
    gait_with_5_2: run
    note: "Running (flight) at 2.0 and 4.0 m/s; walk-run transition at Fr ~ 0.5, v ~ 1.42
      m/s (Section 5.2.1). No durations are tabulated."
  steady_4.0:
    source: "Section 5.2.1, Figure 5.4"
    gait_without_5_2: run
    gait_with_5_2: run
    note: "As steady_2.0."
  acceleration:
    source: "Section 5.2.2"
    acceleration_rate_range_m_s2: [1.12, 4.12]
    note: "Range over all speeds; per-speed values are only in Figure 5.6 (not in the text)."
  deceleration:
    source: "Section 5.2.2"
    deceleration_rate_range_m_s2: [1.13, 2.42]
    note: "Range over all speeds (printed as 2.42 to 1.13)."
  long_horizon_2.0_turn45:
    source: "Section 6.4"
    turn_start_s: 0.86
    speed_range_m_s: [1.72, 2.7]

  # ---- Chapter 6, Table 6.1 (45 deg right turns at four speeds) -------------------------
  # Overshoot and contact/slip shares: the text of Section 6.3.1.
  turn_45_0.5:
    source: "Table 6.1; overshoot and shares: Section 6.3.1"
    duration_mean_ms: 493.16
    duration_var_ms: 4.04
    air_mean_ms: 122.11
    air_var_ms: 2.15
    contact_mean_ms: 371.06
    contact_var_ms: 0.45
    slip_mean_ms: 346.29
    slip_var_ms: 0.45
    overshoot_deg: 0.25
    contact_share_pct: 75.24
    slip_share_of_contact_pct: 93.32
  turn_45_1.0:
    source: "Table 6.1; overshoot and shares: Section 6.3.1"
    duration_mean_ms: 469.75
    duration_var_ms: 7.62
    air_mean_ms: 182.29
    air_var_ms: 7.52
    contact_mean_ms: 287.46
    contact_var_ms: 14.49
    slip_mean_ms: 271.44
    slip_var_ms: 14.49
    overshoot_deg: 10.07
    contact_share_pct: 61.19
    slip_share_of_contact_pct: 94.42
  turn_45_2.0:
    source: "Table 6.1; overshoot and shares: Section 6.3.1"
    duration_mean_ms: 390.20
    duration_var_ms: 0.07
    air_mean_ms: 256.03
    air_var_ms: 0.11
    contact_mean_ms: 134.17
    contact_var_ms: 0.13
    slip_mean_ms: 133.71
    slip_var_ms: 0.13
    overshoot_deg: 21.29
    contact_share_pct: 34.38
    slip_share_of_contact_pct: 99.65
  turn_45_4.0:
    source: "Table 6.1; overshoot and shares: Section 6.3.1"
    duration_mean_ms: 495.54
    duration_var_ms: 2.8
    air_mean_ms: 366.57
    air_var_ms: 1.96
    contact_mean_ms: 128.97
    contact_var_ms: 0.82
    slip_mean_ms: 128.97
    slip_var_ms: 0.82
    overshoot_deg: 35.80
    contact_share_pct: 26.02
    slip_share_of_contact_pct: 100.0

  # ---- Chapter 6, Table 6.2 (right turns at 2 m/s) --------------------------------------
  # The table has no slip-variance row. Overshoot: the thesis gives only a range, and two
  # inconsistent ones: 16.23-24.65 deg (Section 6.3.2) and 5.26-14.12 deg (Section 6.4).
  # Slip share of contact: only the range of the text, 97.75-100 % (Section 6.3.2).
  turn_22.5_2.0:
    source: "Table 6.2; overshoot range: Sections 6.3.2 and 6.4"
    duration_mean_ms: 331.67
    duration_var_ms: 3.55
    air_mean_ms: 195.20
    air_var_ms: 0.59
    contact_mean_ms: 136.47
    contact_var_ms: 1.64
    slip_mean_ms: 133.39
    overshoot_range_deg: [16.23, 24.65]
    slip_share_of_contact_range_pct: [97.75, 100.0]
  turn_30_2.0:
    source: "Table 6.2; overshoot range: Sections 6.3.2 and 6.4"
    duration_mean_ms: 353.46
    duration_var_ms: 1.86
    air_mean_ms: 220.88
    air_var_ms: 0.83
    contact_mean_ms: 132.58
    contact_var_ms: 1.79
    slip_mean_ms: 129.39
    overshoot_range_deg: [16.23, 24.65]
    slip_share_of_contact_range_pct: [97.75, 100.0]
  turn_60_2.0:
    source: "Table 6.2; overshoot range: Sections 6.3.2 and 6.4"
    duration_mean_ms: 484.77
    duration_var_ms: 3.14
    air_mean_ms: 334.46
    air_var_ms: 3.22
    contact_mean_ms: 150.31
    contact_var_ms: 0.92
    slip_mean_ms: 150.12
    overshoot_range_deg: [16.23, 24.65]
    slip_share_of_contact_range_pct: [97.75, 100.0]
  turn_90_2.0:
    source: "Table 6.2; overshoot range: Sections 6.3.2 and 6.4"
    duration_mean_ms: 566.43
    duration_var_ms: 5.76
    air_mean_ms: 341.82
    air_var_ms: 1.27
    contact_mean_ms: 224.61
    contact_var_ms: 3.16
    slip_mean_ms: 224.61
    overshoot_range_deg: [16.23, 24.65]
    slip_share_of_contact_range_pct: [97.75, 100.0]

  # ---- Chapter 6.3.3, left turns at 2 m/s: figures only --------------------------------
  turn_left_2.0:
    source: "Section 6.3.3"
    undershoot_range_deg: [36.23, 39.76]
    note: "No table; overshoot 'present towards the end'; initial undershoot 36.23-39.76 deg
      for all left turns (-30, -45, -60, -90 deg)."
