# Embedded rail (rail glued in a slab groove by a continuous elastomer filling): a
# softer and much more damped continuous support than discrete pads, for the
# mitigation what-if of the predictor (the control-measures paper reports 2-3 dB less curve
# squeal on embedded track). Illustrative values, not a product data sheet:
# - elastomer ("pad") per metre: 100 MN/m^2 vertical, i.e. 60 MN/m per 0.6 m, about a
#   sixth of the medium pad; 80 MN/m^2 lateral because the filling also bears on the
#   web and head; loss factor 0.4 (elastomer fillings: 0.3-0.5);
# - the slab share under one rail stands in for the sleeper mass: 1200 kg/m;
# - slab bearing on its sub-base stands in for the ballast: 1.0e+09 N/m^2 vertical,
#   5.0e+08 N/m^2 lateral, loss factor 0.3.
# Same UIC54 section as the metro presets so that only the support changes.
preset: uic54_medium
name: embedded
beam: timoshenko
support:
  pad_stiffness_vertical_n_m2: 1.0e+08
  pad_stiffness_lateral_n_m2: 8.0e+07
  pad_loss_factor: 0.4
  sleeper_mass_kg_m: 1200.0
  ballast_stiffness_vertical_n_m2: 1.0e+09
  ballast_stiffness_lateral_n_m2: 5.0e+08
  ballast_loss_factor: 0.3
