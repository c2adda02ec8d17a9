# Biped with splayed hips of thesis Section 3.1: a lateral hip link, the body protruding
# upward from its centre and a two-link leg at each end of it.
# Conventions (zero angles, signs, frames) are in docs/model.md. Units: SI, except keys
# ending in _deg, which are degrees. Inertias come from the solid-cylinder formulas
# (3.18)-(3.20); the cylinder axis is each link's local x axis (the hip link's: local y).
schema_version: 1
name: biped
gravity: 9.81                      # m/s^2, along -z of the world frame

body:
  name: body
  mass: 1.0                        # kg
  length: 0.4                      # m
  radius: 0.025                    # m
  base_point: end                  # (x, y, z) is the hip-link centre, the body's lower end

hip_link:                          # rigidly part of the body; axis along the lateral axis
  name: hip
  mass: 0.75
  length: 0.2                      # hip width: the legs hang from its two ends
  radius: 0.025

# (3.40) for the hips (docs/model.md, "The hip limit"): "absolute" limits the thigh's
# absolute pitch theta_hip itself, as the thesis prints (3.40) (the default); "body" limits
# the hip flexion sign * (theta_hip - theta) relative to the body axis (a physical hip stop).
# The hips' limit_deg is read in the chosen reference; the knees are relative in both.
hip_limit: absolute

legs:
  - name: left
    lateral_offset: 0.1            # m, +y (left) end of the hip link
    foot: left_foot
    links:
      - name: left_thigh
        coordinate: theta_left_hip
        joint: left_hip
        mass: 0.75
        length: 0.2
        radius: 0.025
        flexion_sign: -1           # hip flexion positive when the thigh swings forward
        limit_deg: [0.0, 135.0]
      - name: left_shank
        coordinate: theta_left_knee
        joint: left_knee
        mass: 0.75
        length: 0.2
        radius: 0.025
        flexion_sign: 1            # knee flexion positive when the foot swings backward
        limit_deg: [0.0, 135.0]
  - name: right
    lateral_offset: -0.1
    foot: right_foot
    links:
      - name: right_thigh
        coordinate: theta_right_hip
        joint: right_hip
        mass: 0.75
        length: 0.2
        radius: 0.025
        flexion_sign: -1
        limit_deg: [0.0, 135.0]
      - name: right_shank
        coordinate: theta_right_knee
        joint: right_knee
        mass: 0.75
        length: 0.2
        radius: 0.025
        flexion_sign: 1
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
  theta_deg: [0.0, 180.0]          # 90 deg = body upright
  psi_deg: [-90.0, 90.0]
  theta_left_hip_deg: [0.0, 180.0] # not in the thesis: every leg link points below horizontal
  theta_left_knee_deg: [0.0, 180.0]
  theta_right_hip_deg: [0.0, 180.0]
  theta_right_knee_deg: [0.0, 180.0]

q_rest:                            # all links vertical and stacked, feet on the ground
  position_m: {x: 0.0, y: 0.0, z: 0.4}
  angles_deg: {phi: 0.0, theta: 90.0, psi: 0.0, theta_left_hip: 90.0, theta_left_knee: 90.0,
               theta_right_hip: 90.0, theta_right_knee: 90.0}
