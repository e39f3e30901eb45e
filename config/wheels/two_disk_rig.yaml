# Lower disk of the UQ two-disk rolling contact test rig (two-disk rig paper):
# a = 0.2125 m outer radius, b = 0.0325 m inner radius, h = 0.015 m (Table 2).
# Frequencies: FEA (Strand 7, 2 % mesh) and impact-hammer values of its
# Table 3: 391 Hz (1,0), 531 Hz (2,0) (hammer; FEA 542), 1138 Hz (3,0)
# (hammer; FEA 1134), 2046 Hz (4,0) (hammer; FEA 2026), 2544 Hz (0,1) (FEA),
# radial modes 1164 Hz and 3403 Hz (FEA, sec. 3.2), and the shaft/bearing
# mode near 107-127 Hz (sec. 3.3).
# Modal masses and damping from sec. 4.2: 107 Hz mode m = 1.305 kg,
# c = 93.95 N s/m (zeta = c / (2 m omega) = 0.0536); 1138 Hz mode m = 0.223 kg,
# k = 1.14e7 N/m, c = 14.35 N s/m (zeta = 0.0045). The other modes' masses
# (0.22-0.5 kg) and damping (0.005) are estimates of the same order.
# frequency_uncertainty: the hammer-measured modes (531, 1138, 2046 Hz) carry 0.5 %
# (an assumption: the paper gives no repeatability of its impact tests); the
# FEA-only modes keep the 2 % default (Table 3: FEA and hammer differ by 0.4-2 %).
name: two_disk_rig
diameter_m: 0.425
source: two-disk rig paper, Tables 2-3 and sec. 4.2
radiation:
  radius_m: 0.2125
  radiating_area_m2: 0.28     # both faces of the annulus, 2*pi*(a^2 - b^2)
  modal_mass_kg: 16.3         # gamma * area / 2 per face = 117.75 * 0.1386
modes:
  - {family: rigid,  n: 0,       frequency_hz: 107.0,  damping_ratio: 0.0536, modal_mass_kg: 1.305, phi_lateral: 1.0}
  - {family: axial,  n: 1, m: 0, frequency_hz: 391.0,  damping_ratio: 0.005,  modal_mass_kg: 0.40,  phi_lateral: 1.0, phi_vertical: 0.05, phi_rotation: -8.0}
  - {family: axial,  n: 2, m: 0, frequency_hz: 531.0,  damping_ratio: 0.005,  modal_mass_kg: 0.25,  phi_lateral: 1.0, phi_vertical: 0.05, phi_rotation: -8.0, frequency_uncertainty: 0.005}
  - {family: axial,  n: 3, m: 0, frequency_hz: 1138.0, damping_ratio: 0.0045, modal_mass_kg: 0.223, phi_lateral: 1.0, phi_vertical: 0.05, phi_rotation: -8.0, frequency_uncertainty: 0.005}
  - {family: radial, n: 2,       frequency_hz: 1164.0, damping_ratio: 0.005,  modal_mass_kg: 0.50,  phi_lateral: 0.1, phi_vertical: 1.0}
  - {family: axial,  n: 4, m: 0, frequency_hz: 2046.0, damping_ratio: 0.005,  modal_mass_kg: 0.22,  phi_lateral: 1.0, phi_vertical: 0.05, phi_rotation: -8.0, frequency_uncertainty: 0.005}
  - {family: axial,  n: 0, m: 1, frequency_hz: 2544.0, damping_ratio: 0.005,  modal_mass_kg: 0.30,  phi_lateral: 0.6, phi_vertical: 0.05, phi_rotation: 6.0}
  - {family: radial, n: 3,       frequency_hz: 3403.0, damping_ratio: 0.005,  modal_mass_kg: 0.50,  phi_lateral: 0.1, phi_vertical: 1.0}
