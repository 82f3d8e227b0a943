# SimConfig of the SpectraQuest gearbox's first stage (bags/measured), for
#   gear-model-gap BAG --model src/gear_model_gap/config/spectraquest.yaml
# The source documents neither module, face width, wheel bodies nor torque: every value
# below except the tooth counts (inferred from the spectrum, bag key teeth_basis) is CHOSEN
# for a small bench gearbox. Wheel bodies: solid steel discs (7850 kg/m^3) of the pitch
# radius, 10 mm bore: m = rho pi (r^2 - b^2) B, J = m (r^2 + b^2) / 2.
# Speed and sample rate come from the bag (nominal_rpm, frames).
input_torque_nm: 5.0        # 2 N m + 0.1 N m per % load at 30 % (CHOSEN; undocumented)
load_torque_nm: 12.5        # T_M x 80/32
pair:
  module_m: 0.0015
  face_width_m: 0.012
  pinion:
    teeth: 32
    mass_kg: 0.14087
    inertia_kgm2: 4.761e-05
  gear:
    teeth: 80
    mass_kg: 1.03578
    inertia_kgm2: 0.001916
spall:                      # geometry of a pit the model may add (extra_spall), scaled to m
  radius_m: 0.0004
  depth_m: 0.0003
  count: 3
