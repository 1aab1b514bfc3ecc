# Knee device template: moment-curve (Zarrugh & Radcliffe 1976 style, seed 002)
# Knee moment as a smooth function of knee angle, one table while flexing and one while
# extending (blended by the direction of motion), an extension bumper over the final 2°
# of extension, and the constant axis friction. Equations: docs/devices.md ("moment-curve").
#
# The table values are PLAUSIBLE, NOT DIGITISED DATA: seed 002 used Zarrugh & Radcliffe's
# (1976) moment-angle curve of a single-axis knee but does not reproduce it. The shape
# below is that of a swing-controlled single-axis knee: flexion resistance that grows with
# flexion (cylinder compression + extension aid), and while extending an extension aid at
# large flexion turning into terminal damping near extension. Replace with your device's
# measured curve. SI units (angles in rad; the comments give degrees). Positive moment =
# flexing. The tables EXCLUDE the axis friction (the prosthesis' friction_Nm setting).
template: moment-curve
description: >-
  Zarrugh & Radcliffe-style single-axis knee: moment tables versus knee angle for flexing
  and extending, blended smoothly by the direction of motion, with an extension bumper
  active over the final 2° of extension and constant axis friction.
parameters:
  #                  0°    10°       20°       30°       40°       50°       60°       70°       80°       90°
  flexing_angle_rad: [0.0, 0.174533, 0.349066, 0.523599, 0.698132, 0.872665, 1.047198, 1.221730, 1.396263, 1.570796]
  flexing_moment_Nm: [-0.5, -1.0, -1.6, -2.4, -3.4, -4.6, -6.2, -8.2, -10.8, -14.0]
  extending_angle_rad: [0.0, 0.174533, 0.349066, 0.523599, 0.698132, 0.872665, 1.047198, 1.221730, 1.396263, 1.570796]
  extending_moment_Nm: [1.0, 0.6, 0.0, -0.6, -1.2, -1.8, -2.4, -3.0, -3.6, -4.2]
  # Hinge width 0.02 rad (1.1°), well under a quarter of the 10° table step: the curve
  # passes exactly through every point and stays within |slope change|·w·ln2 of the
  # piecewise-linear one (here ≤ 0.15 N·m, next to the 90° end); beyond the table it
  # rounds off within about w and then holds a constant.
  table_smoothing_rad: 0.02
  # Flexing/extending blend over ±0.1 rad/s around zero knee velocity (swing velocities are
  # 3-6 rad/s, so the blend only acts at the turning point of peak flexion).
  direction_smoothing_rad_per_s: 0.1
  # Friction tanh width, as in the pneumatic template.
  friction_smoothing_rad_per_s: 0.05
  # Extension bumper active over the final 2.0° of extension (Zarrugh & Radcliffe 1976 via
  # seed 002): engagement at 2° = 0.034907 rad. 3000 N·m/rad absorbs about 1.8 J over those
  # 2°, the kinetic energy of a 0.15 kg·m² shank extending at 5 rad/s; beyond full extension
  # it keeps pushing (about 105 N·m at 0°). Damping 5 N·m·s/rad, onset width 0.001 rad.
  bumper_engagement_angle_rad: 0.034907
  bumper_stiffness_Nm_per_rad: 3000.0
  bumper_damping_Nm_s_per_rad: 5.0
  bumper_smoothing_rad: 0.001
