# Monobloc metro wheel, 0.86 m diameter, at the nominal tread contact point.
#
# Frequencies of the 0-nodal-circle axial modes (n,0), n = 0..4: the 860 mm
# metro wheel of the control-measures paper (section 4, from its FE model and
# FRF tests): 353 Hz (0,0), 265 Hz (1,0), 468 Hz (2,0), 1167 Hz (3,0),
# 2008 Hz (4,0). Chiello 2022 (section 3.1) uses a 0.86 m wheel with 37 FE
# modes below 6250 Hz and finds its (4,0) at 1856 Hz.
# (n,0) for n = 5..8 are extrapolated with the nearly constant spacing of
# about 1.05-1.1 kHz per nodal diameter that monobloc wheels show above n = 4
# (Thompson 2009, Fig. 5.x; review Fig. 10): representative, not measured.
# Radial (n,R) and 1-nodal-circle (n,1) modes: frequencies after the review's
# Fig. 9/10 for a 0.84 m wheel ((2,R) 2220 Hz, (2,1) 2901 Hz), other n spaced
# as in that figure.
#
# Damping: zeta = 1e-4 for the axial, radial and 1-circle modes above 400 Hz
# (Chiello 2022: 0.01 %; review section 3.1: order 1e-4 for n > 2); the
# n = 0 and n = 1 modes couple with the axle and bearings and are far more
# damped (review section 3.1).
#
# Mass-normalised amplitudes at the contact (1/sqrt(kg)): representative
# values of FE models of monobloc wheels: lateral modal mass at the tread
# about 80 kg for (n,0), n >= 2 (phi_lateral = 1/sqrt(80) = 0.112); the
# vertical participation of axial modes about 0.2 of the lateral one; the
# tyre rotation about 5 rad/m times the lateral amplitude (the web's slope at
# the rim over a 0.2 m lever). These are what doc/model.md calls phi_n0,
# phi_t0 and phi_rot. Sign of phi_rot: the lateral offset x is positive
# towards the field side (De Beer 2003; squeal_ros.model.curving), and De
# Beer's measurements squeal for field-side offsets (x s0 > 0, his Fig. 12):
# the normal/tangential coupling destabilises where x phi_rot phi_t < 0, so
# the (n,0) modes carry phi_rot of the opposite sign to phi_lateral.
# Replace all of them with your wheel's FE or TWINS modes.
name: metro_monobloc
diameter_m: 0.86
source: control-measures paper sec. 4 (n<=4 frequencies); Chiello 2022 sec. 3.1; review Figs 9-10
radiation:
  radius_m: 0.43
  radiating_area_m2: 1.2     # both web faces and tyre sides, 2*pi*(0.43^2 - 0.09^2) * ~1.1
  modal_mass_kg: 240.0       # web and tyre (total wheel about 320 kg, hub excluded)
modes:
  - {family: axial, n: 0, m: 0, frequency_hz: 353.0,  damping_ratio: 1.0e-2, phi_vertical: 0.016, phi_lateral: 0.082, phi_rotation: -0.41}
  - {family: axial, n: 1, m: 0, frequency_hz: 265.0,  damping_ratio: 5.0e-3, phi_vertical: 0.018, phi_lateral: 0.091, phi_rotation: -0.46}
  - {family: axial, n: 2, m: 0, frequency_hz: 468.0,  damping_ratio: 1.0e-4, phi_vertical: 0.022, phi_lateral: 0.112, phi_rotation: -0.56}
  - {family: axial, n: 3, m: 0, frequency_hz: 1167.0, damping_ratio: 1.0e-4, phi_vertical: 0.022, phi_lateral: 0.112, phi_rotation: -0.56}
  - {family: axial, n: 4, m: 0, frequency_hz: 2008.0, damping_ratio: 1.0e-4, phi_vertical: 0.022, phi_lateral: 0.112, phi_rotation: -0.56}
  - {family: axial, n: 5, m: 0, frequency_hz: 3060.0, damping_ratio: 1.0e-4, phi_vertical: 0.022, phi_lateral: 0.112, phi_rotation: -0.56}
  - {family: axial, n: 6, m: 0, frequency_hz: 4140.0, damping_ratio: 1.0e-4, phi_vertical: 0.022, phi_lateral: 0.112, phi_rotation: -0.56}
  - {family: axial, n: 7, m: 0, frequency_hz: 5230.0, damping_ratio: 1.0e-4, phi_vertical: 0.022, phi_lateral: 0.112, phi_rotation: -0.56}
  - {family: axial, n: 8, m: 0, frequency_hz: 6330.0, damping_ratio: 1.0e-4, phi_vertical: 0.022, phi_lateral: 0.112, phi_rotation: -0.56}
  - {family: radial, n: 2, frequency_hz: 2220.0, damping_ratio: 1.0e-4, phi_vertical: 0.100, phi_lateral: 0.030, phi_rotation: 0.15}
  - {family: radial, n: 3, frequency_hz: 2640.0, damping_ratio: 1.0e-4, phi_vertical: 0.100, phi_lateral: 0.030, phi_rotation: 0.15}
  - {family: radial, n: 4, frequency_hz: 3150.0, damping_ratio: 1.0e-4, phi_vertical: 0.100, phi_lateral: 0.030, phi_rotation: 0.15}
  - {family: radial, n: 5, frequency_hz: 3720.0, damping_ratio: 1.0e-4, phi_vertical: 0.100, phi_lateral: 0.030, phi_rotation: 0.15}
  - {family: radial, n: 6, frequency_hz: 4330.0, damping_ratio: 1.0e-4, phi_vertical: 0.100, phi_lateral: 0.030, phi_rotation: 0.15}
  - {family: axial, n: 2, m: 1, frequency_hz: 2901.0, damping_ratio: 1.0e-4, phi_vertical: 0.015, phi_lateral: 0.060, phi_rotation: 0.30}
  - {family: axial, n: 3, m: 1, frequency_hz: 3420.0, damping_ratio: 1.0e-4, phi_vertical: 0.015, phi_lateral: 0.060, phi_rotation: 0.30}
  - {family: axial, n: 4, m: 1, frequency_hz: 4050.0, damping_ratio: 1.0e-4, phi_vertical: 0.015, phi_lateral: 0.060, phi_rotation: 0.30}
  - {family: axial, n: 5, m: 1, frequency_hz: 4760.0, damping_ratio: 1.0e-4, phi_vertical: 0.015, phi_lateral: 0.060, phi_rotation: 0.30}
  - {family: axial, n: 6, m: 1, frequency_hz: 5520.0, damping_ratio: 1.0e-4, phi_vertical: 0.015, phi_lateral: 0.060, phi_rotation: 0.30}
