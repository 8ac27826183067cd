# A design study: a longer body with stiffer position drives, and the foot spring-damper held at the
# paper's optimum while the rest is optimised.
# Run it:  hexapod-gym optimize --study examples/studies/long_body_stiff_drives.yaml
name: long_body_stiff_drives
description: "body 480 mm long (outer coxae 400 mm apart), drive gains ×1.5, feet fixed at the paper's optimum"

constants:
  geometry:
    # Body shell length (paper: 400 mm) and the X distance of the outer coxa pairs (paper: 320 mm).
    body_length: 480 mm
    leg_span_x: 400 mm
  masses:
    # The longer shell, its mass scaled with its length (assumed; paper's shell 0.40 kg at 400 mm).
    body_shell: 480 g
  drive:
    # Proportional and derivative gains of the motor position controller ×1.5 (the paper's model: 3 V/rad,
    # 0.01 V·s/rad, assumed there too).
    kp_volt_per_rad: 4.5
    kd_volt_s_per_rad: 0.015

search:
  # held at the paper's optimum (Table 7, two-step 120 × 40: 19592 N/m in step 1, 319.16 N·s/m in step 2)
  foot_spring_stiffness: {fixed: 19.592 kN/m}
  foot_damping: {fixed: 319.16 N*s/m}

scenarios:
  - {name: flat, weight: 2}
  - {name: uphill30, weight: 1}
  - {name: downhill30, weight: 1}
  # and a loaded walk on flat ground: the longer body is meant to carry more
  - {slope_deg: 0, payload_kg: 1 kg, weight: 1}
