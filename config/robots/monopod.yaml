# Monopod of thesis Section 3.1: a body link with a two-link leg joined at its centre.
# Conventions (zero angles, signs, frames) are in docs/model.md. Units: SI, except keys
# ending in _deg, which are degrees. Inertias come from the solid-cylinder formulas
# (3.18)-(3.20); the cylinder axis is each link's local x axis (see docs/model.md).
schema_version: 1
name: monopod
gravity: 9.81                      # m/s^2, along -z of the world frame

body:
  name: body
  mass: 1.0                        # kg
  length: 0.4                      # m
  radius: 0.025                    # m
  # Where the base point (x, y, z) sits on the body axis: "center" = the body's centre
  # (the leg hangs from the middle of the body link), "end" = its lower end.
  base_point: center

hip_link: null                     # no lateral hip link: the leg is at the base point

# (3.40) for the hips (docs/model.md, "The hip limit"): "absolute" limits the thigh's
# absolute pitch theta_hip itself, as the thesis prints (3.40) (the default); "body" limits
# the hip flexion sign * (theta_hip - theta) relative to the body axis (a physical hip stop).
# The hips' limit_deg is read in the chosen reference; the knees are relative in both.
hip_limit: absolute

legs:
  - name: leg
    lateral_offset: 0.0            # m, along the body's lateral (+y, left) axis
    foot: foot
    links:
      - name: thigh
        coordinate: theta_hip      # absolute pitch of this link
        joint: hip                 # actuated joint to the parent (the body)
        mass: 0.75
        length: 0.2
        radius: 0.025
        # (3.40) on flexion = sign * (child pitch - parent pitch); hip flexion is
        # positive when the thigh swings forward of the body axis.
        flexion_sign: -1
        limit_deg: [0.0, 135.0]
      - name: shank
        coordinate: theta_knee
        joint: knee
        mass: 0.75
        length: 0.2
        radius: 0.025
        flexion_sign: 1            # knee flexion positive when the foot swings backward
        limit_deg: [0.0, 135.0]

motor:                             # T-Motor AK10-9, linear speed-torque model (3.38)
  name: T-Motor AK10-9
  stall_torque_Nm: 54.0
  no_load_speed_rad_s: 47.1

bounds:                            # Section 3.2.7; a task may override x and y
  x_m: [-2.0, 2.0]
  y_m: [-2.0, 2.0]
  z_m: [0.0, 2.0]
  phi_deg: [-45.0, 45.0]
  theta_deg: [0.0, 180.0]          # 90 deg = body axis vertical
  psi_deg: [-90.0, 90.0]
  theta_hip_deg: [0.0, 180.0]      # not in the thesis: every leg link points below horizontal
  theta_knee_deg: [0.0, 180.0]

q_rest:                            # all links vertical and stacked, foot on the ground
  position_m: {x: 0.0, y: 0.0, z: 0.4}
  angles_deg: {phi: 0.0, theta: 90.0, psi: 0.0, theta_hip: 90.0, theta_knee: 90.0}
