# subject.yaml: one subject of tfswing, here an INTACT (healthy reference) limb: thigh, shank
# and foot (3 segments), no prosthesis. Field by field: docs/subject-format.md.
# Every value below is a PLACEHOLDER: replace it with the subject's own measurements, then
# run "tfswing check <this folder>". Units are in the key suffix (height_m or height_cm, ...);
# values are converted to SI once, on read.
format_version: 1
id: "EXAMPLE"                # plain name (letters, digits, _ - .); must equal the folder name
side: right                  # right | left: the modelled side; left-side trials are mirrored on read
sex: male                    # female | male | null
age_years: 30                # > 0 and <= 120 years, or null
height_m: 1.70               # body height, >= 0.5 and <= 2.5 m (or height_cm)
mass_kg: 70.0                # body mass, >= 10 and <= 300 kg
residual_length_m: null      # null: intact limb (no prosthesis: section)

files:                       # paths relative to this folder; they must stay inside it
  muscle_geometry: muscle_geometry.yaml
  isometric: null            # isometric.csv (hip_angle_deg, flexion_moment_Nm, extension_moment_Nm) if measured
  trials:
    - file: trials/walk01.csv
      format: auto           # auto (from the extension .c3d/.csv/.trc) | c3d | csv | trc
      events: auto           # auto (file, else force plate, else kinematics) | file | forceplate | kinematics
      knee_friction_Nm: null # (prosthesis only)
      fastest: false         # true: walked as fast as possible

markers:                     # labels as they appear in the trial files
  hip: RGTR                  # greater trochanter / hip centre (needed by hip_centre_method: marker)
  knee: RKNE
  ankle: RANK
  toe: RTOE
  heel: RHEE
  pelvis: {RASI: RASI, LASI: LASI, RPSI: RPSI, LPSI: LPSI}   # role: label; roles RASI LASI RPSI LPSI SACR
  hip_centre_method: marker  # marker | harrington2007 | davis1991

filter:                      # zero-lag Butterworth low-pass of the markers
  cutoff_Hz: 8.0             # > 0 and <= 50 Hz
  order: 4                   # 1 to 8

# segments:                  # optional overrides of the segment regressions (de Leva 1996)
#   shank: {mass_kg: 3.3, length_m: 0.43, com_x_m: 0.0, com_y_m: -0.19, inertia_kgm2: 0.05}
#   foot: {mass_kg: 1.0, inertia_kgcm2: 40}
passive_joint_moments: true  # Piazza & Delp 1996 passive hip and knee moments (seed 003)

fit:                         # options of tfswing fit (see the amputee template)
  starts: 5
  seed: 0

settings:                    # other keys are passed to the commands as given
  toe_x_m: 0.15              # toe point in the foot frame (origin at the ankle, x towards the toe)
  toe_y_m: -0.05
