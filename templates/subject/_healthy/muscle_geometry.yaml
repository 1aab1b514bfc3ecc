# muscle_geometry.yaml: an INTACT limb's muscles (hip, knee and ankle), PLACEHOLDER values:
# F0, l0, l_TS and pennation of the Delp 1990 muscle set (gait2392); points after gait2392
# (pelvis points shifted to the hip joint centre), moved so that every musculotendon length
# at the neutral pose of a 1.70 m subject is within about 15 % of l0 + l_TS.
# Field by field: docs/subject-format.md. Frames: pelvis and thigh (origin at the hip joint
# centre), shank (origin at the knee axis, ankle at (0, -shank length)), foot (origin at the
# ankle, x towards the toe); x forward, y up, seen from the subject's right; the same numbers
# for a left or a right limb. Healthy reference limbs give max_isometric_force_N; pcsa_cm2 is
# then optional.
format_version: 1
muscles:
  psoas:
    hip_action: flexor
    max_isometric_force_N: 1113
    force_ratio_group: iliopsoas
    origin: {segment: pelvis, x_mm: 6.0, y_mm: 175.0}
    via:
      - {segment: pelvis, x_mm: 46.9, y_mm: 9.1}
    insertion: {segment: thigh, x_mm: 1.6, y_mm: -50.7}
    optimal_fiber_length_m: 0.100
    tendon_slack_length_m: 0.160
    pennation_at_optimal_deg: 8.0
  iliacus:
    hip_action: flexor
    max_isometric_force_N: 1073
    force_ratio_group: iliopsoas
    origin: {segment: pelvis, x_mm: 0.0, y_mm: 120.0}
    via:
      - {segment: pelvis, x_mm: 44.9, y_mm: 11.1}
    insertion: {segment: thigh, x_mm: 1.7, y_mm: -54.3}
    optimal_fiber_length_m: 0.100
    tendon_slack_length_m: 0.100
    pennation_at_optimal_deg: 7.0
  rectus_femoris:
    hip_action: flexor
    max_isometric_force_N: 1169
    origin: {segment: pelvis, x_mm: 41.2, y_mm: 35.0}
    insertion: {segment: shank, x_mm: 45.0, y_mm: 0.0}   # the patella, carried by the shank (no patella body)
    optimal_fiber_length_m: 0.114
    tendon_slack_length_m: 0.310
    pennation_at_optimal_deg: 5.0
  gluteus_maximus:
    hip_action: extensor
    max_isometric_force_N: 1944
    origin: {segment: pelvis, x_mm: -95.0, y_mm: 105.0}
    via:
      - {segment: pelvis, x_mm: -90.0, y_mm: 0.0}
    insertion: {segment: thigh, x_mm: -15.0, y_mm: -130.0}
    optimal_fiber_length_m: 0.147
    tendon_slack_length_m: 0.127
  hamstrings:
    hip_action: extensor
    max_isometric_force_N: 1288
    origin: {segment: pelvis, x_mm: -48.5, y_mm: -31.4}
    insertion: {segment: shank, x_mm: -30.0, y_mm: -60.0}
    optimal_fiber_length_m: 0.080
    tendon_slack_length_m: 0.359
    pennation_at_optimal_deg: 15.0
  biceps_femoris_short:
    hip_action: none
    max_isometric_force_N: 804
    origin: {segment: thigh, x_mm: 5.0, y_mm: -211.1}
    insertion: {segment: shank, x_mm: -10.1, y_mm: -72.5}
    optimal_fiber_length_m: 0.173
    tendon_slack_length_m: 0.089
    pennation_at_optimal_deg: 23.0
  vastus_intermedius:
    hip_action: none
    max_isometric_force_N: 1365
    origin: {segment: thigh, x_mm: 29.0, y_mm: -192.4}
    insertion: {segment: shank, x_mm: 45.0, y_mm: 0.0}   # the patella, carried by the shank
    optimal_fiber_length_m: 0.087
    tendon_slack_length_m: 0.136
    pennation_at_optimal_deg: 3.0
  gastrocnemius:
    hip_action: none
    max_isometric_force_N: 1558
    origin: {segment: thigh, x_mm: -20.0, y_mm: -395.0}
    insertion: {segment: foot, x_mm: -44.0, y_mm: -11.0}   # calcaneus
    optimal_fiber_length_m: 0.060
    tendon_slack_length_m: 0.390
    pennation_at_optimal_deg: 17.0
  soleus:
    hip_action: none
    max_isometric_force_N: 3549
    origin: {segment: shank, x_mm: -2.4, y_mm: -140.0}
    insertion: {segment: foot, x_mm: -44.0, y_mm: -11.0}
    optimal_fiber_length_m: 0.050
    tendon_slack_length_m: 0.250
    pennation_at_optimal_deg: 25.0
  tibialis_anterior:
    hip_action: none
    max_isometric_force_N: 905
    origin: {segment: shank, x_mm: 17.9, y_mm: -140.0}
    via:
      - {segment: shank, x_mm: 32.9, y_mm: -395.1}
    insertion: {segment: foot, x_mm: 68.0, y_mm: -24.0}   # medial cuneiform
    optimal_fiber_length_m: 0.098
    tendon_slack_length_m: 0.223
    pennation_at_optimal_deg: 5.0
