# muscle_geometry.yaml: the residual-limb muscles, as measured on MRI. Field by field:
# docs/subject-format.md. Every value is a PLACEHOLDER (plausible, after seed 000: four
# muscles, iliopsoas and gluteus maximus each split in two = six actuators).
#
# Points are fixed in a segment frame, sagittal plane seen from the subject's right, x forward,
# y up: pelvis (origin at the hip joint centre), thigh (origin at the hip joint centre, femur
# axis pointing down: thigh points have y < 0). The same numbers serve a left or a right limb
# (nothing is mirrored). In a residual limb no muscle attaches to the shank or foot, and thigh
# points lie above the femur end (y >= -(residual_length_m + 2 cm)).
# Coordinates in mm as MRI gives them (x_mm, y_mm), or x_m/y_m, x_cm/y_cm.
# optimal_fiber_length_m / tendon_slack_length_m: NORMAL-LIMB reference values (Delp 1990,
# gait2392), which the fit scales (non-transected) or frees (transected muscles).
format_version: 1
muscles:
  psoas:
    hip_action: flexor             # flexor | extensor | none: the isometric test that fully activates it
    transected: false              # true: cut at the amputation, myodesis to the femur stump
    pcsa_cm2: 6.0                  # physiological cross-sectional area, > 0 and <= 200 cm² (or pcsa_mm2)
    force_ratio_group: iliopsoas   # muscles split from one share a group (null: none)
    origin: {segment: pelvis, x_mm: 6.0, y_mm: 154.8}      # segment: pelvis | thigh | shank | foot
    via:                                                   # via points in path order (may be empty: [])
      - {segment: pelvis, x_mm: 46.9, y_mm: 9.1}           # in front of the iliopectineal eminence
    insertion: {segment: thigh, x_mm: 1.6, y_mm: -50.7}    # lesser trochanter
    optimal_fiber_length_m: 0.100  # > 0 and <= 0.5 m
    tendon_slack_length_m: 0.160   # > 0 and <= 1 m
    pennation_at_optimal_deg: 8.0  # >= 0 and <= 68.75° (1.2 rad), default 0
    max_contraction_velocity_per_s: 10.0   # in optimal fibre lengths per second, default 10
    slow_twitch_fraction: 0.5      # 0 to 1 (metabolics), default 0.5
    max_isometric_force_N: null    # known F0 (healthy reference limbs); null: from the fit
    source: "placeholder; Delp 1990 reference lengths"
  iliacus:
    hip_action: flexor
    transected: false
    pcsa_cm2: 7.0
    force_ratio_group: iliopsoas
    origin: {segment: pelvis, x_mm: 3.3, y_mm: 102.6}
    via:
      - {segment: pelvis, x_mm: 44.9, y_mm: 11.1}
    insertion: {segment: thigh, x_mm: 1.7, y_mm: -54.3}
    optimal_fiber_length_m: 0.100
    tendon_slack_length_m: 0.100
    pennation_at_optimal_deg: 7.0
    source: "placeholder; Delp 1990 reference lengths"
  rectus_femoris:
    hip_action: flexor
    transected: true               # inserted at the distal end of the residual femur (myodesis)
    pcsa_cm2: 5.0
    origin: {segment: pelvis, x_mm: 41.2, y_mm: 35.0}
    insertion: {segment: thigh, x_mm: 30.0, y_mm: -170.0}
    optimal_fiber_length_m: 0.114
    tendon_slack_length_m: 0.310
    pennation_at_optimal_deg: 5.0
    source: "placeholder; Delp 1990 reference lengths"
  gluteus_maximus_via:
    hip_action: extensor
    transected: false
    pcsa_cm2: 12.0
    force_ratio_group: gluteus_maximus
    origin: {segment: pelvis, x_mm: -95.0, y_mm: 105.0}
    via:
      - {segment: pelvis, x_mm: -90.0, y_mm: 0.0}          # behind the ischial tuberosity
    insertion: {segment: thigh, x_mm: -20.0, y_mm: -100.0}
    optimal_fiber_length_m: 0.147
    tendon_slack_length_m: 0.127
    source: "placeholder; Delp 1990 reference lengths"
  gluteus_maximus_straight:
    hip_action: extensor
    transected: false
    pcsa_cm2: 10.0
    force_ratio_group: gluteus_maximus
    origin: {segment: pelvis, x_mm: -75.0, y_mm: 130.0}
    insertion: {segment: thigh, x_mm: -25.0, y_mm: -95.0}
    optimal_fiber_length_m: 0.142
    tendon_slack_length_m: 0.125
    pennation_at_optimal_deg: 5.0
    source: "placeholder; Delp 1990 reference lengths"
  hamstrings:
    hip_action: extensor
    transected: true
    pcsa_cm2: 9.0
    origin: {segment: pelvis, x_mm: -48.5, y_mm: -31.4}    # ischial tuberosity
    insertion: {segment: thigh, x_mm: -25.0, y_mm: -170.0}
    optimal_fiber_length_m: 0.080
    tendon_slack_length_m: 0.359
    pennation_at_optimal_deg: 15.0
    source: "placeholder; Delp 1990 reference lengths (semimembranosus)"
