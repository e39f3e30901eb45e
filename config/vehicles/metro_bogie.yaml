# Metro car on two-axle bogies: the vehicle of Chiello et al. 2022 (sec. 3.1)
# as far as the paper gives it, completed with typical metro values.
#
# axle_load_n: 2 x 51 kN, the wheel normal load N = 51 kN of Chiello 2022 sec. 3.1.
# wheel_radius_m: the 86 cm monobloc wheel of Chiello 2022 sec. 3.1.
# bogie_wheelbase_m: 2.3 m, a typical metro bogie; not in the paper.
# curving_factor: 1.0, the mid-chord position of a rigid bogie (lower bound;
#   alpha = (wheelbase/2) / R, see squeal_ros/model/curving.py). It gives
#   11.5 mrad at R = 100 m and Chiello's 11 mrad at R = 105 m; the paper does
#   not give its curve radius, so this is a consistency check, not a fit.
# centre_of_gravity_height_m, equivalent_conicity, flangeway_clearance_m:
#   representative values (loaded metro car body; worn metro wheel profile;
#   new standard-gauge wheelset in 1435 mm track), not from the papers.
name: metro_bogie
source: Chiello et al. 2022 sec. 3.1 (load, wheel); typical metro values otherwise
bogie_wheelbase_m: 2.3
axle_load_n: 102000.0
wheel_radius_m: 0.43
centre_of_gravity_height_m: 1.3
curving_factor: 1.0
equivalent_conicity: 0.2
flangeway_clearance_m: 0.005
